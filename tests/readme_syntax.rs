//! The README's own dictionary syntax is what the engine reads: every
//! `key { ... }` example of the `cylinderCloudProperties` table (entries
//! written out with their values, the "as shown" defaults, and the
//! alternatives named in the table) is parsed and validated as a user who
//! copies it would, so the documentation cannot drift from the parser.

mod common;

use cylflow::config::CloudProperties;

/// The backticked snippets of the table rows between `### constant/
/// cylinderCloudProperties` and the next heading that are complete
/// dictionary entries (a key, braces and `;`, no placeholders).
fn readme_snippets() -> Vec<String> {
    let text = std::fs::read_to_string(common::repo_root().join("README.md")).unwrap();
    let start = text
        .find("### `constant/cylinderCloudProperties`")
        .expect("README has the cylinderCloudProperties table");
    let rest = &text[start..];
    let end = rest[4..].find("\n#").map_or(rest.len(), |i| i + 4);
    let mut out = Vec::new();
    for line in rest[..end].lines().filter(|l| l.starts_with("| `")) {
        for (k, piece) in line.split('`').enumerate() {
            let complete = k % 2 == 1
                && piece.contains('{')
                && piece.trim_end().ends_with('}')
                && piece.contains(';')
                && !piece.contains("..")
                && !piece.contains("NAME")
                // `gas { type uniform; rho; nu; ... }` lists the keys only.
                && !piece.contains("; rho;")
                && !piece.contains("endTime;");
            if complete {
                out.push(piece.replace("\\|", "|"));
            }
        }
    }
    out
}

/// A minimal valid case around `snippet`, read through
/// `CloudProperties::read` (parse and validate, as `cylflow check` does).
fn read_with(name: &str, snippet: &str) -> Result<CloudProperties, String> {
    let dir = common::repo_root()
        .join("target")
        .join("test-cases")
        .join(name);
    std::fs::create_dir_all(dir.join("constant")).unwrap();
    // Inside a block (`cells { grid {..} }` of collisions) or an entry of its own.
    let entry = if snippet.starts_with("cells ") {
        format!("collisions {{ {snippet} }}")
    } else {
        snippet.to_string()
    };
    let text = format!(
        "FoamFile {{ version 2.0; format ascii; class dictionary; object cylinderCloudProperties; }}\n\
         classes {{ a {{ length 0.01; diameter 0.002; density 500; number 2; }} }}\n\
         injection {{ type random; min (0 0 0); max (0.1 0.1 0.1); orientation random; }}\n\
         {entry}\n"
    );
    std::fs::write(dir.join("constant/cylinderCloudProperties"), text).unwrap();
    CloudProperties::read(&dir).map_err(|e| e.to_string())
}

#[test]
fn every_dictionary_example_of_the_readme_is_accepted() {
    let snippets = readme_snippets();
    // The table's blocks: forces, collisions (and its grid cells), walls,
    // solids stress, turbulence, coupling, plates.
    for key in [
        "forces {",
        "collisions {",
        "walls {",
        "solidsStress {",
        "turbulence {",
        "coupling {",
    ] {
        assert!(
            snippets.iter().any(|s| s.starts_with(key)),
            "no `{key} ... }}` example found in the README table: {snippets:?}"
        );
    }
    assert!(
        snippets.iter().any(|s| s.starts_with("cells {")),
        "{snippets:?}"
    );
    for (k, s) in snippets.iter().enumerate() {
        if let Err(e) = read_with(&format!("readme_syntax_{k}"), s) {
            panic!("the README's `{s}` is rejected: {e}");
        }
    }
}
