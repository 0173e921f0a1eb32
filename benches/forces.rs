//! Element forces + integration throughput (element-steps per second) for
//! 1e3..1e6 cylinders of 4 elements, on 1 and 2 rayon threads.
//!
//! Two measurements: wall-clock time (criterion's default), and process CPU
//! time (`CLOCK_PROCESS_CPUTIME_ID`, all threads), whose throughput is
//! element-steps per CPU-second = per core. The CPU-time figures stay
//! meaningful on the shared 2-core CI/dev machine, where wall time mostly
//! measures the other processes' load.

use criterion::measurement::{Measurement, ValueFormatter};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use cylflow::dynamics::{advance, quat_from_euler};
use cylflow::physics::{DragModelName, ForceSettings, ForceWorkspace, GasSample, compute_forces};
use cylflow::state::{Cloud, ParticleClass, Vec3};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::time::Duration;

fn setup(n: usize) -> (Cloud, Vec<GasSample>) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let mut c = Cloud {
        classes: vec![ParticleClass {
            name: "c".into(),
            length: 6e-3,
            diameter: 2e-3,
            density: 800.0,
            n_elements: 4,
        }],
        ..Default::default()
    };
    for i in 0..n {
        let q = quat_from_euler(
            rng.random::<f64>() * std::f64::consts::TAU,
            rng.random::<f64>() * std::f64::consts::PI,
            rng.random::<f64>() * std::f64::consts::TAU,
        );
        let v = Vec3::new(rng.random(), rng.random(), rng.random());
        c.push(
            i as u64,
            0,
            Vec3::zeros(),
            v,
            q,
            Vec3::new(rng.random(), rng.random(), rng.random()),
        );
    }
    let gas = (0..4 * n)
        .map(|_| {
            let mut g = GasSample::at_rest(1.2, 1.8e-5, Vec3::new(0.0, 0.0, -9.81));
            g.u = Vec3::new(rng.random(), rng.random(), 3.0 * rng.random::<f64>());
            // Dense and dilute cells: both Gidaspow branches.
            g.alpha = 0.5 + 0.5 * rng.random::<f64>();
            g
        })
        .collect();
    (c, gas)
}

/// Process CPU time in seconds.
fn process_cpu() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes the timespec we pass and nothing else.
    unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + 1e-9 * t.tv_nsec as f64
}

/// Criterion measurement: process CPU time (ns).
struct CpuTime;

impl Measurement for CpuTime {
    type Intermediate = f64;
    type Value = f64;
    fn start(&self) -> f64 {
        process_cpu()
    }
    fn end(&self, start: f64) -> f64 {
        process_cpu() - start
    }
    fn add(&self, a: &f64, b: &f64) -> f64 {
        a + b
    }
    fn zero(&self) -> f64 {
        0.0
    }
    fn to_f64(&self, v: &f64) -> f64 {
        v * 1e9
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        &CpuFormatter
    }
}

struct CpuFormatter;

impl ValueFormatter for CpuFormatter {
    fn scale_values(&self, _typical: f64, values: &mut [f64]) -> &'static str {
        for v in values.iter_mut() {
            *v *= 1e-6;
        }
        "ms(cpu)"
    }
    fn scale_throughputs(
        &self,
        _typical: f64,
        throughput: &Throughput,
        values: &mut [f64],
    ) -> &'static str {
        let n = match throughput {
            Throughput::Elements(n) => *n as f64,
            _ => 1.0,
        };
        for v in values.iter_mut() {
            *v = n / (*v * 1e-9) * 1e-6;
        }
        "Melem/cpu-s"
    }
    fn scale_for_machines(&self, _values: &mut [f64]) -> &'static str {
        "ns(cpu)"
    }
}

fn bench_wall(cr: &mut Criterion) {
    bench(cr, "wall");
}

fn bench_cpu(cr: &mut Criterion<CpuTime>) {
    bench(cr, "cpu");
}

fn bench<M: Measurement>(cr: &mut Criterion<M>, label: &str) {
    let gravity = Vec3::new(0.0, 0.0, -9.81);
    for model in [DragModelName::Gidaspow, DragModelName::HoelzerSommerfeld] {
        let settings = ForceSettings {
            drag_model: model,
            ..Default::default()
        };
        let mut group = cr.benchmark_group(format!("forces+advance/{label}/{model:?}"));
        group
            .sample_size(10)
            .warm_up_time(Duration::from_millis(500))
            .measurement_time(Duration::from_secs(2));
        for &n in &[1_000usize, 10_000, 100_000, 1_000_000] {
            let (mut cloud, gas) = setup(n);
            let mut ws = ForceWorkspace::new();
            group.throughput(Throughput::Elements(4 * n as u64));
            for threads in [1usize, 2] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                group.bench_with_input(BenchmarkId::new(format!("{threads}thr"), n), &n, |b, _| {
                    b.iter(|| {
                        pool.install(|| {
                            compute_forces(&mut cloud, &gas, &settings, gravity, &mut ws).unwrap();
                            advance(&mut cloud, &mut ws, 1e-4).unwrap();
                        })
                    })
                });
            }
        }
        group.finish();
    }
}

criterion_group!(wall, bench_wall);
criterion_group! {
    name = cpu;
    config = Criterion::default().with_measurement(CpuTime);
    targets = bench_cpu
}
criterion_main!(wall, cpu);
