//! The cost of one write time of the particles (what the background writer
//! of a run, `cylflow::output::writer`, does while the steps go on): the
//! ParaView file (`.vtp`, vtkio's XML writer,
//! base64 arrays) and the checkpoint (`cylflow.state`, bincode), each
//! written through a temporary file with fsync and rename, for the
//! Goldschmidt bed's 24,750 beads and the riser's 3000 stalks. Best and
//! median of 10 writes each, milliseconds; the conversion to XML text
//! alone is timed too.
//!
//! `cargo bench --bench output`.

use cylflow::output::checkpoint;
use cylflow::output::vtp::{cloud_to_vtk, write_vtp};
use cylflow::state::{Cloud, ParticleClass, Quat, Vec3};
use std::time::Instant;
use vtkio::xml::Compressor;

fn cloud(n: usize, class: ParticleClass) -> Cloud {
    let mut c = Cloud {
        classes: vec![class],
        ..Default::default()
    };
    for i in 0..n {
        let f = i as f64;
        c.push(
            i as u64,
            0,
            Vec3::new(1e-3 * (f % 97.0), 1e-3 * (f % 89.0), 1e-4 * f),
            Vec3::new(0.1, -0.2, 0.3 + 1e-6 * f),
            Quat::from_scaled_axis(Vec3::new(0.3, 0.1 * (f % 7.0), 0.2)),
            Vec3::new(5.0, 0.0, -2.0),
        );
    }
    c
}

/// Best and median of `reps` runs of `f`, in ms.
fn time(reps: usize, mut f: impl FnMut()) -> (f64, f64) {
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    (t[0], t[reps / 2])
}

fn main() {
    let dir = std::env::temp_dir().join(format!("cylflow-bench-output-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("bench directory");
    let scenes = [
        (
            "Goldschmidt bed, 24750 beads",
            cloud(
                24_750,
                ParticleClass {
                    name: "bead".into(),
                    length: 0.0,
                    diameter: 0.0025,
                    density: 2526.0,
                    n_elements: 1,
                },
            ),
        ),
        (
            "riser, 3000 stalks",
            cloud(
                3000,
                ParticleClass {
                    name: "stalk".into(),
                    length: 0.02,
                    diameter: 0.004,
                    density: 300.0,
                    n_elements: 4,
                },
            ),
        ),
    ];
    println!("output: one write time, ms (best, median of 10)");
    for (name, c) in &scenes {
        let (xb, xm) = time(10, || {
            let xml = cloud_to_vtk(c, "bench")
                .try_into_xml_format(Compressor::None, 0)
                .expect("xml");
            std::hint::black_box(xml.to_string());
        });
        let (vb, vm) = time(10, || {
            write_vtp(&dir.join("c.vtp"), c, "bench").expect("vtp")
        });
        let (cb, cm) = time(10, || {
            checkpoint::write_file(&dir.join("cylflow.state"), c, &0u64).expect("checkpoint")
        });
        println!(
            "{name}: vtp {vb:.1} / {vm:.1} (of which XML text {xb:.1} / {xm:.1}), \
             checkpoint {cb:.1} / {cm:.1}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
