//! Helpers shared by the integration tests that run real OpenFOAM processes.
//!
//! The OpenFOAM build of the project lives in `build/` of the checkout
//! (`build/bin/cylflowFoam`, `build/lib/*.so`), made by `scripts/setup`, which
//! the README's test command runs before `cargo test`.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// The checkout's root (where Cargo.toml is).
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The project's OpenFOAM build folder.
pub fn build_dir() -> PathBuf {
    repo_root().join("build")
}

/// Fails the test with a clear message when the OpenFOAM build is missing.
pub fn ensure_built() {
    let solver = build_dir().join("bin").join("cylflowFoam");
    assert!(
        solver.is_file(),
        "{} is missing: run scripts/setup (the README's test command does)",
        solver.display()
    );
}

/// A command for an OpenFOAM application (ours from build/bin first, then
/// Debian's /usr/bin), run in `case` with the environment Debian's OpenFOAM needs.
pub fn foam_command(app: &str, case: &Path) -> Command {
    let bin = build_dir().join("bin");
    let lib = build_dir().join("lib");
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let ld = match std::env::var("LD_LIBRARY_PATH") {
        Ok(v) if !v.is_empty() => format!("{}:{}", lib.display(), v),
        _ => lib.display().to_string(),
    };
    let exe = if bin.join(app).is_file() {
        bin.join(app)
    } else {
        PathBuf::from(app)
    };
    let mut cmd = Command::new(exe);
    cmd.current_dir(case)
        .env("WM_PROJECT_DIR", "/usr/share/openfoam")
        .env("PATH", path)
        .env("LD_LIBRARY_PATH", ld)
        .env("FOAM_SIGFPE", "1")
        // Open MPI refuses to run as root without these (CI runs as root).
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1");
    cmd
}

/// Runs an OpenFOAM application to completion; panics with its log on failure.
pub fn run_foam(app: &str, case: &Path, args: &[&str]) -> String {
    let out = foam_command(app, case)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot start {app}: {e}"));
    let log = output_text(&out);
    assert!(
        out.status.success(),
        "{app} failed in {}:\n{log}",
        case.display()
    );
    log
}

/// Standard output and error of a finished process, as one text.
pub fn output_text(out: &std::process::Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// Runs `cylflow run CASE --no-progress EXTRA...` (the binary of this
/// build) to completion; panics with its output on failure, returns it.
pub fn run_cylflow(case: &Path, extra: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_cylflow"))
        .arg("run")
        .arg(case)
        .arg("--no-progress")
        .args(extra)
        .output()
        .expect("start cylflow");
    let log = output_text(&out);
    assert!(
        out.status.success(),
        "cylflow run {} failed:\n{log}",
        case.display()
    );
    log
}

/// A fresh scratch copy of a case folder under target/test-cases/NAME.
pub fn scratch_case(src: &Path, name: &str) -> PathBuf {
    let dst = repo_root().join("target").join("test-cases").join(name);
    if dst.exists() {
        std::fs::remove_dir_all(&dst).expect("remove old scratch case");
    }
    copy_dir(src, &dst);
    dst
}

fn copy_dir(src: &Path, dst: &Path) {
    std::fs::create_dir_all(dst).expect("create scratch dir");
    for entry in std::fs::read_dir(src).unwrap_or_else(|e| panic!("{}: {e}", src.display())) {
        let entry = entry.expect("dir entry");
        let to = dst.join(entry.file_name());
        if entry.file_type().expect("file type").is_dir() {
            copy_dir(&entry.path(), &to);
        } else {
            std::fs::copy(entry.path(), &to).expect("copy file");
        }
    }
}

/// A scratch copy of an OpenFOAM example case (e.g. from
/// /usr/share/doc/openfoam-examples), with every `NAME.gz` file unpacked to
/// `NAME`: Debian may ship example files compressed, and foamDictionary
/// would otherwise edit a new uncompressed copy beside the original.
pub fn scratch_example(src: &Path, name: &str) -> PathBuf {
    let dst = scratch_case(src, name);
    gunzip_tree(&dst);
    dst
}

fn gunzip_tree(dir: &Path) {
    for entry in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.expect("dir entry").path();
        if path.is_dir() {
            gunzip_tree(&path);
        } else if path.extension().is_some_and(|e| e == "gz") {
            let file = std::fs::File::open(&path)
                .unwrap_or_else(|e| panic!("open {}: {e}", path.display()));
            let mut text = Vec::new();
            std::io::Read::read_to_end(&mut flate2::read::GzDecoder::new(file), &mut text)
                .unwrap_or_else(|e| panic!("gunzip {}: {e}", path.display()));
            std::fs::write(path.with_extension(""), text).expect("write unpacked file");
            std::fs::remove_file(&path).expect("remove .gz file");
        }
    }
}

/// Removes what a run generated from a case copy (written times, logs,
/// processor folders, the mesh), keeping the inputs `0/`, `constant/` and
/// `system/`, so that a copy of a checkout's case that has been run starts
/// clean.
pub fn strip_to_inputs(case: &Path) {
    for entry in std::fs::read_dir(case).unwrap_or_else(|e| panic!("{}: {e}", case.display())) {
        let entry = entry.expect("dir entry");
        let name = entry.file_name().to_string_lossy().into_owned();
        if matches!(name.as_str(), "0" | "constant" | "system") {
            continue;
        }
        let path = entry.path();
        if path.is_dir() {
            std::fs::remove_dir_all(&path).expect("remove generated folder");
        } else if name.starts_with("log.") || name.ends_with(".foam") {
            std::fs::remove_file(&path).expect("remove generated file");
        }
    }
    let mesh = case.join("constant").join("polyMesh");
    if mesh.is_dir() {
        std::fs::remove_dir_all(&mesh).expect("remove old mesh");
    }
}

/// Sets `entry` (a `/`-separated keyword path) to `value` in the dictionary
/// `file` (relative to `case`) with foamDictionary.
pub fn set_entry(case: &Path, file: &str, entry: &str, value: &str) {
    run_foam(
        "foamDictionary",
        case,
        &["-entry", entry, "-set", value, file],
    );
}

/// The time folders written in `case` (numeric names other than `0`), in
/// time order, as they are named on disk.
pub fn written_times(case: &Path) -> Vec<String> {
    let mut times: Vec<(f64, String)> = std::fs::read_dir(case)
        .unwrap_or_else(|e| panic!("{}: {e}", case.display()))
        .filter_map(|e| {
            let e = e.ok()?;
            let name = e.file_name().to_string_lossy().into_owned();
            let t: f64 = name.parse().ok()?;
            (e.path().is_dir() && t != 0.0).then_some((t, name))
        })
        .collect();
    times.sort_by(|a, b| a.0.total_cmp(&b.0));
    times.into_iter().map(|(_, n)| n).collect()
}

/// The numbers of an OpenFOAM ascii field file (`volScalarField`,
/// `volVectorField`, `surfaceScalarField`, ...), read for exact comparisons.
///
/// Every field entry (`internalField`, and each `value`, `inletValue`,
/// `refValue`, ... of every patch) becomes one [`FieldEntry`]; the other
/// patch entries (`type`, ...) are kept as text. Written with writeFormat
/// ascii and writePrecision 17, the decimal text of a double reads back to the
/// same double, so comparing these numbers compares the solver's doubles bit
/// for bit.
#[derive(Debug, Clone)]
pub struct FoamField {
    /// The file's `class` (volScalarField, surfaceScalarField, ...).
    pub class: String,
    /// Field entries: `internalField` first, then `boundaryField/PATCH/KEY`.
    pub entries: Vec<FieldEntry>,
    /// Non-numeric entries as `(path, text)`, e.g. `("boundaryField/walls/type", "noSlip")`.
    pub text: Vec<(String, String)>,
}

/// One field-valued entry of a [`FoamField`].
#[derive(Debug, Clone)]
pub struct FieldEntry {
    /// `internalField` or `boundaryField/PATCH/KEY`.
    pub path: String,
    /// `true` for `uniform V`: `values` holds the single value V.
    pub uniform: bool,
    /// Components per element: 1 scalar, 3 vector, 6 symmTensor, 9 tensor.
    pub width: usize,
    /// Element-major values (`x y z` of element 0, then element 1, ...).
    pub values: Vec<f64>,
}

impl FoamField {
    /// The entry at `path` (e.g. `internalField`).
    pub fn entry(&self, path: &str) -> Option<&FieldEntry> {
        self.entries.iter().find(|e| e.path == path)
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Punct(char),
    Word(String),
}

fn tokenize(text: &str) -> Vec<Tok> {
    let b = text.as_bytes();
    let mut toks = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if c.is_ascii_whitespace() {
            i += 1;
        } else if c == b'/' && b.get(i + 1) == Some(&b'/') {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if c == b'/' && b.get(i + 1) == Some(&b'*') {
            i += 2;
            while i + 1 < b.len() && !(b[i] == b'*' && b[i + 1] == b'/') {
                i += 1;
            }
            i += 2;
        } else if b"(){};[]".contains(&c) {
            toks.push(Tok::Punct(c as char));
            i += 1;
        } else if c == b'"' {
            let start = i;
            i += 1;
            while i < b.len() && b[i] != b'"' {
                i += 1;
            }
            i += 1;
            toks.push(Tok::Word(text[start..i.min(b.len())].to_string()));
        } else {
            let start = i;
            while i < b.len() && !b[i].is_ascii_whitespace() && !b"(){};[]\"".contains(&b[i]) {
                i += 1;
            }
            toks.push(Tok::Word(text[start..i].to_string()));
        }
    }
    toks
}

/// A dictionary entry: a keyword with either a sub-dictionary or the tokens
/// of its value (up to the `;`).
enum Item {
    Dict(String, Vec<Item>),
    Value(String, Vec<Tok>),
}

fn parse_dict(toks: &[Tok], pos: &mut usize, file: &Path) -> Vec<Item> {
    let mut items = Vec::new();
    while *pos < toks.len() {
        let key = match &toks[*pos] {
            Tok::Punct('}') => {
                *pos += 1;
                return items;
            }
            Tok::Punct(';') => {
                *pos += 1;
                continue;
            }
            Tok::Word(w) => w.clone(),
            Tok::Punct(c) => panic!(
                "{}: unexpected '{c}' where a keyword was expected",
                file.display()
            ),
        };
        *pos += 1;
        if toks.get(*pos) == Some(&Tok::Punct('{')) {
            *pos += 1;
            let sub = parse_dict(toks, pos, file);
            items.push(Item::Dict(key, sub));
            continue;
        }
        let start = *pos;
        let mut depth = 0i32;
        while *pos < toks.len() {
            match toks[*pos] {
                Tok::Punct('(' | '{' | '[') => depth += 1,
                Tok::Punct(')' | '}' | ']') => depth -= 1,
                Tok::Punct(';') if depth == 0 => break,
                _ => {}
            }
            *pos += 1;
        }
        items.push(Item::Value(key, toks[start..*pos].to_vec()));
        *pos += 1;
    }
    items
}

fn num(tok: Option<&Tok>, what: &str) -> f64 {
    match tok {
        Some(Tok::Word(w)) => w
            .parse()
            .unwrap_or_else(|_| panic!("{what}: '{w}' is not a number")),
        other => panic!("{what}: expected a number, found {other:?}"),
    }
}

/// Reads one element (a number or a parenthesised tuple) at `pos`.
fn element(toks: &[Tok], pos: &mut usize, out: &mut Vec<f64>, what: &str) -> usize {
    if toks.get(*pos) == Some(&Tok::Punct('(')) {
        *pos += 1;
        let mut n = 0;
        while toks.get(*pos) != Some(&Tok::Punct(')')) {
            out.push(num(toks.get(*pos), what));
            *pos += 1;
            n += 1;
        }
        *pos += 1;
        n
    } else {
        out.push(num(toks.get(*pos), what));
        *pos += 1;
        1
    }
}

/// Parses `uniform V` or `nonuniform List<T> N (...)` / `N{V}`; `None` when
/// the tokens are not a field value.
fn field_value(path: &str, toks: &[Tok], what: &str) -> Option<FieldEntry> {
    let Some(Tok::Word(kind)) = toks.first() else {
        return None;
    };
    let mut pos = 1;
    let mut values = Vec::new();
    match kind.as_str() {
        "uniform" => {
            let width = element(toks, &mut pos, &mut values, what);
            Some(FieldEntry {
                path: path.to_string(),
                uniform: true,
                width,
                values,
            })
        }
        "nonuniform" => {
            // `nonuniform List<T> N (...)`; an empty list may be written
            // without its type, as `nonuniform 0()`.
            let list = match toks.get(1) {
                Some(Tok::Word(w)) if w.starts_with("List<") => {
                    pos = 2;
                    w.as_str()
                }
                _ => "List<scalar>",
            };
            let width = match list {
                "List<scalar>" => 1,
                "List<vector>" => 3,
                "List<symmTensor>" => 6,
                "List<tensor>" => 9,
                "List<sphericalTensor>" => 1,
                other => panic!("{what}: unknown list type {other}"),
            };
            let n = num(toks.get(pos), what) as usize;
            pos += 1;
            match toks.get(pos) {
                Some(Tok::Punct('(')) => {
                    pos += 1;
                    for _ in 0..n {
                        let w = element(toks, &mut pos, &mut values, what);
                        assert_eq!(w, width, "{what}: element of {w} components in a {list}");
                    }
                    assert_eq!(
                        toks.get(pos),
                        Some(&Tok::Punct(')')),
                        "{what}: list of {n} elements does not end after {n} elements"
                    );
                }
                // `N{V}`: N copies of V (how OpenFOAM writes a list of equal values).
                Some(Tok::Punct('{')) => {
                    pos += 1;
                    let mut one = Vec::new();
                    element(toks, &mut pos, &mut one, what);
                    for _ in 0..n {
                        values.extend_from_slice(&one);
                    }
                }
                other => panic!("{what}: expected '(' or '{{' after the size, found {other:?}"),
            }
            Some(FieldEntry {
                path: path.to_string(),
                uniform: false,
                width,
                values,
            })
        }
        _ => None,
    }
}

fn tokens_text(toks: &[Tok]) -> String {
    toks.iter()
        .map(|t| match t {
            Tok::Punct(c) => c.to_string(),
            Tok::Word(w) => w.clone(),
        })
        .collect::<Vec<_>>()
        .join(" ")
}

fn collect(items: &[Item], prefix: &str, field: &mut FoamField, file: &Path) {
    for item in items {
        match item {
            Item::Dict(key, sub) => {
                if key == "FoamFile" {
                    for s in sub {
                        if let Item::Value(k, v) = s
                            && k == "class"
                        {
                            field.class = tokens_text(v);
                        }
                    }
                } else {
                    collect(sub, &format!("{prefix}{key}/"), field, file);
                }
            }
            Item::Value(key, toks) => {
                let path = format!("{prefix}{key}");
                let what = format!("{} entry {path}", file.display());
                match field_value(&path, toks, &what) {
                    Some(entry) => field.entries.push(entry),
                    None => field.text.push((path, tokens_text(toks))),
                }
            }
        }
    }
}

/// Reads an OpenFOAM ascii field file (panics with the file name on error:
/// test helper).
pub fn read_field(file: &Path) -> FoamField {
    let text = std::fs::read_to_string(file)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", file.display()));
    let toks = tokenize(&text);
    let mut pos = 0;
    let items = parse_dict(&toks, &mut pos, file);
    let mut field = FoamField {
        class: String::new(),
        entries: Vec::new(),
        text: Vec::new(),
    };
    collect(&items, "", &mut field, file);
    assert!(
        field.entry("internalField").is_some(),
        "{} has no internalField (binary or not a field file?)",
        file.display()
    );
    field
}

/// Describes element `i` of an entry: a cell of a volume field's
/// internalField, an internal face of a surface field's, or a patch face.
fn element_name(class: &str, path: &str, i: usize) -> String {
    if path == "internalField" {
        if class.starts_with("surface") {
            format!("internal face {i}")
        } else {
            format!("cell {i}")
        }
    } else {
        format!("{path} face {i}")
    }
}

fn component_name(width: usize, c: usize) -> String {
    match width {
        1 => String::new(),
        3 => format!(" component {}", ["x", "y", "z"][c]),
        _ => format!(" component {c}"),
    }
}

/// Compares two readings of the same field bit for bit. `Err` names the
/// first difference: entry, cell or face, component and both values.
pub fn compare_exact(a: &FoamField, b: &FoamField) -> Result<(), String> {
    if a.class != b.class {
        return Err(format!("class {} vs {}", a.class, b.class));
    }
    if a.text != b.text {
        let first = a
            .text
            .iter()
            .zip(&b.text)
            .find(|(x, y)| x != y)
            .map(|(x, y)| format!("{} = '{}' vs {} = '{}'", x.0, x.1, y.0, y.1))
            .unwrap_or_else(|| format!("{} vs {} text entries", a.text.len(), b.text.len()));
        return Err(format!("non-numeric entries differ: {first}"));
    }
    if a.entries.len() != b.entries.len() {
        return Err(format!(
            "{} vs {} field entries",
            a.entries.len(),
            b.entries.len()
        ));
    }
    for (x, y) in a.entries.iter().zip(&b.entries) {
        if x.path != y.path || x.uniform != y.uniform || x.width != y.width {
            return Err(format!(
                "entry {} ({}uniform, width {}) vs {} ({}uniform, width {})",
                x.path,
                if x.uniform { "" } else { "non" },
                x.width,
                y.path,
                if y.uniform { "" } else { "non" },
                y.width
            ));
        }
        if x.values.len() != y.values.len() {
            return Err(format!(
                "{}: {} vs {} values",
                x.path,
                x.values.len(),
                y.values.len()
            ));
        }
        if let Some(k) =
            (0..x.values.len()).find(|&k| x.values[k].to_bits() != y.values[k].to_bits())
        {
            let (i, c) = (k / x.width, k % x.width);
            return Err(format!(
                "{}{}: {:e} vs {:e} (difference {:e})",
                element_name(&a.class, &x.path, i),
                component_name(x.width, c),
                x.values[k],
                y.values[k],
                x.values[k] - y.values[k]
            ));
        }
    }
    Ok(())
}

/// The largest difference between two readings of the same field, relative
/// to the field's largest magnitude: `max |a - b| / max |a|` over all
/// entries, elements and components (uniform entries compared as their one
/// value). Returns the ratio and where the largest difference is. A
/// structural mismatch (different entries or sizes) is an `Err`.
pub fn max_relative_difference(a: &FoamField, b: &FoamField) -> Result<(f64, String), String> {
    if a.entries.len() != b.entries.len() {
        return Err(format!(
            "{} vs {} field entries",
            a.entries.len(),
            b.entries.len()
        ));
    }
    let mut max_abs = 0.0f64;
    let mut max_diff = 0.0f64;
    let mut at = String::from("nowhere (fields equal)");
    for (x, y) in a.entries.iter().zip(&b.entries) {
        if x.path != y.path || x.width != y.width || x.values.len() != y.values.len() {
            return Err(format!(
                "entry {} ({} values of width {}) vs {} ({} values of width {})",
                x.path,
                x.values.len(),
                x.width,
                y.path,
                y.values.len(),
                y.width
            ));
        }
        for (k, (&u, &v)) in x.values.iter().zip(&y.values).enumerate() {
            max_abs = max_abs.max(u.abs());
            let d = (u - v).abs();
            if d > max_diff || d.is_nan() {
                max_diff = d;
                at = format!(
                    "{}{}: {:e} vs {:e}",
                    element_name(&a.class, &x.path, k / x.width),
                    component_name(x.width, k % x.width),
                    u,
                    v
                );
            }
        }
    }
    let rel = if max_abs > 0.0 {
        max_diff / max_abs
    } else {
        max_diff
    };
    Ok((rel, at))
}

/// The number printed right after the first `key` in a command's output
/// (up to the next space, comma or line end); panics naming the key and
/// the output when there is none.
pub fn number_after(text: &str, key: &str) -> f64 {
    let at = text
        .find(key)
        .unwrap_or_else(|| panic!("no `{key}` in:\n{text}"));
    let rest = &text[at + key.len()..];
    let end = rest.find([' ', ',', '\n']).unwrap_or(rest.len());
    rest[..end]
        .parse()
        .unwrap_or_else(|_| panic!("`{key}` then {rest}"))
}

/// Whether a process's output shows a panic: Rust's own message, or the
/// report of cylflow's panic hook (`cylflow::error::INTERNAL_ERROR`). Bad
/// input must never show one.
pub fn shows_a_panic(text: &str) -> bool {
    text.contains("panicked") || text.contains(cylflow::error::INTERNAL_ERROR)
}
