//! Settings validation and run-time input errors name the entry and what
//! was expected (no panics on user input).

use cylflow::contacts::walls::{WallPolygon, WallSet, WallSettings};
use cylflow::contacts::{CollisionCells, CollisionSettings, CollisionStage};
use cylflow::error::Error;
use cylflow::state::{Cloud, ParticleClass, Quat, Vec3};
use std::path::Path;

fn entry_of(e: Error) -> (String, String) {
    match e {
        Error::Input { entry, message, .. } => (entry, message),
        other => panic!("expected an input error, got {other}"),
    }
}

#[test]
fn bad_settings_name_the_entry() {
    let file = Path::new("constant/cylinderCloudProperties");
    assert!(CollisionSettings::default().validate(file).is_ok());
    let cases = [
        (
            CollisionSettings {
                restitution: 1.2,
                ..Default::default()
            },
            "collisions.restitution",
        ),
        (
            CollisionSettings {
                friction: -0.1,
                ..Default::default()
            },
            "collisions.friction",
        ),
        (
            CollisionSettings {
                weight: 0.0,
                ..Default::default()
            },
            "collisions.weight",
        ),
        (
            CollisionSettings {
                max_probability: 1.5,
                ..Default::default()
            },
            "collisions.maxProbability",
        ),
        (
            CollisionSettings {
                cells: CollisionCells::Grid { spacing: -1.0 },
                ..Default::default()
            },
            "collisions.cells",
        ),
    ];
    for (s, entry) in cases {
        let (got, message) = entry_of(s.validate(file).unwrap_err());
        assert_eq!(got, entry);
        assert!(!message.is_empty());
    }
    let w = WallSettings {
        restitution: -0.5,
        friction: 0.3,
    };
    // The same key in the walls block: the entry says which.
    assert_eq!(
        entry_of(w.validate(file).unwrap_err()).0,
        "walls.restitution"
    );
}

fn two_spheres() -> Cloud {
    let mut c = Cloud {
        classes: vec![ParticleClass {
            name: "s".into(),
            length: 0.0,
            diameter: 1e-3,
            density: 1000.0,
            n_elements: 1,
        }],
        ..Default::default()
    };
    c.push(
        0,
        0,
        Vec3::zeros(),
        Vec3::x(),
        Quat::identity(),
        Vec3::zeros(),
    );
    c.push(
        1,
        0,
        Vec3::zeros(),
        -Vec3::x(),
        Quat::identity(),
        Vec3::zeros(),
    );
    c
}

#[test]
fn run_time_errors_instead_of_panics() {
    // Mesh mode with fewer volumes than cells.
    let mut c = two_spheres();
    c.cell = vec![0, 0];
    let mut stage = CollisionStage::new(CollisionSettings::default(), 10);
    assert!(matches!(
        stage.run(&mut c, &[1.0; 3], 1e-3, 0, 1),
        Err(Error::Runtime(_))
    ));
    // Grid mode with a particle beyond the grid's range.
    let mut c = two_spheres();
    c.pos[1] = Vec3::new(1e9, 0.0, 0.0);
    let mut stage = CollisionStage::new(
        CollisionSettings {
            cells: CollisionCells::Grid { spacing: 1e-3 },
            ..Default::default()
        },
        0,
    );
    assert!(matches!(
        stage.run(&mut c, &[], 1e-3, 0, 1),
        Err(Error::Runtime(_))
    ));
    // Non-finite velocity.
    let mut c = two_spheres();
    c.vel[0] = Vec3::new(f64::NAN, 0.0, 0.0);
    let mut stage = CollisionStage::new(
        CollisionSettings {
            cells: CollisionCells::Grid { spacing: 1.0 },
            ..Default::default()
        },
        0,
    );
    assert!(matches!(
        stage.run(&mut c, &[], 1e-3, 0, 1),
        Err(Error::Runtime(_))
    ));
    // A degenerate wall face.
    let bad = WallPolygon {
        vertices: vec![Vec3::zeros(), Vec3::x()],
        centre: Vec3::zeros(),
        normal_out: Vec3::z(),
    };
    assert!(matches!(WallSet::from_faces([bad]), Err(Error::Runtime(_))));
}
