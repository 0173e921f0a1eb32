//! A stable-Rust, coverage-blind mutation fuzzer of the engine's input
//! readers (issue #15). Not part of the test run: `scripts/fuzz` builds and
//! runs it for a time budget per target.
//!
//! ```text
//! fuzz run TARGET SECONDS [CORPUS_DIR]   fuzz TARGET for SECONDS
//! fuzz replay TARGET FILE...             run saved inputs, print each result
//! ```
//!
//! `run` is a supervisor: it starts a worker process (this binary, `worker`)
//! that mutates seeds and runs the target on each input in a thread of 8 MiB
//! stack (the main thread's) under `catch_unwind`, and copies each input
//! into a shared mapping before running it. A panic is caught in the worker;
//! a hang (one input running for more than [`HANG`]), a stack overflow or a
//! memory blow-up (more than [`MEMORY_CAP`] live, see [`Capped`]) kill or
//! abort the worker, and the supervisor saves the input it finds in the
//! mapping, then starts a new worker. Every such input is saved as
//! `CORPUS_DIR/TARGET/<hash>` (default `tests/fuzz_corpus`), which
//! `tests/fuzz_regressions.rs` replays. The exit status is non-zero when any
//! input failed.

#[path = "../../tests/binary_mesh/mod.rs"]
mod binary_mesh;
#[path = "../../tests/fuzz_targets/mod.rs"]
mod targets;

mod mutate;
mod seeds;

use memmap2::MmapMut;
use mutate::{MAX_INPUT, Rng};
use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use std::sync::atomic::{AtomicPtr, AtomicU64, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// An input running longer than this is a hang. The slowest valid inputs
/// (a dictionary's `10000000{0}`, the largest uniform list it may hold, read
/// by two readers) take about a second in this build.
const HANG: Duration = Duration::from_secs(3);
/// Live heap above this is a memory blow-up: no input of at most 256 KiB
/// needs it (the largest legitimate use is a few tens of MiB).
const MEMORY_CAP: usize = 1 << 30;
/// Stack of the thread that runs the target: the size of the main thread's
/// (where `cylflow` reads its inputs).
const STACK: usize = 8 << 20;

/// Slots of the mapping the worker and the supervisor share (u64 each),
/// then the current input's bytes.
mod slot {
    pub const EXECS: usize = 0;
    pub const PANICS: usize = 1;
    /// 1 while an input runs.
    pub const BUSY: usize = 2;
    pub const LEN: usize = 3;
    /// The allocation size that broke [`super::MEMORY_CAP`], 0 if none.
    pub const OOM: usize = 4;
    /// Slowest input so far (microseconds).
    pub const SLOWEST: usize = 5;
    pub const ACCEPTED: usize = 6;
    pub const DATA: usize = 64;
}

/// The system allocator with a cap on live bytes: an allocation beyond
/// [`MEMORY_CAP`] records its size in the shared mapping and fails (the
/// process then aborts, and the supervisor reports a memory blow-up with
/// the input). Counting instead of an address-space limit keeps the cap on
/// the heap, not on the mappings and thread stacks.
struct Capped;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static SHARED: AtomicPtr<AtomicU64> = AtomicPtr::new(std::ptr::null_mut());

unsafe impl GlobalAlloc for Capped {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let before = LIVE.fetch_add(l.size(), Ordering::Relaxed);
        if before + l.size() > MEMORY_CAP {
            LIVE.fetch_sub(l.size(), Ordering::Relaxed);
            let s = SHARED.load(Ordering::Relaxed);
            if !s.is_null() {
                // SAFETY: SHARED points at the mapping's slots, alive until exit.
                unsafe { (*s.add(slot::OOM)).store(l.size() as u64, Ordering::Relaxed) };
            }
            return std::ptr::null_mut();
        }
        // SAFETY: forwarded as is.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        LIVE.fetch_sub(l.size(), Ordering::Relaxed);
        // SAFETY: forwarded as is.
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static ALLOC: Capped = Capped;

/// The shared mapping (a file in the scratch folder).
struct Shared {
    map: MmapMut,
}

impl Shared {
    fn create(path: &Path) -> std::io::Result<Shared> {
        let f = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(true)
            .open(path)?;
        f.set_len((slot::DATA * 8 + MAX_INPUT) as u64)?;
        Self::open(path)
    }
    fn open(path: &Path) -> std::io::Result<Shared> {
        let f = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .open(path)?;
        // SAFETY: the file is ours; the two processes access the slots as
        // atomics and the data only while the other side does not.
        let map = unsafe { MmapMut::map_mut(&f)? };
        Ok(Shared { map })
    }
    fn slot(&self, i: usize) -> &AtomicU64 {
        // SAFETY: page-aligned mapping, 8-aligned slot inside it.
        unsafe { &*(self.map.as_ptr() as *const AtomicU64).add(i) }
    }
    fn get(&self, i: usize) -> u64 {
        self.slot(i).load(Ordering::SeqCst)
    }
    fn set(&self, i: usize, v: u64) {
        self.slot(i).store(v, Ordering::SeqCst)
    }
    fn put_input(&mut self, input: &[u8]) {
        let n = input.len().min(MAX_INPUT);
        self.map[slot::DATA * 8..slot::DATA * 8 + n].copy_from_slice(&input[..n]);
        self.set(slot::LEN, n as u64);
    }
    fn input(&self) -> Vec<u8> {
        let n = (self.get(slot::LEN) as usize).min(MAX_INPUT);
        self.map[slot::DATA * 8..slot::DATA * 8 + n].to_vec()
    }
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A short name for a saved input, the same on every run: its XXH3-64, as
/// the checkpoints' checksum (the corpus's older files carry FNV-1a
/// names; their contents are what counts).
fn hash(b: &[u8]) -> String {
    format!("{:016x}", xxhash_rust::xxh3::xxh3_64(b))
}

fn save(corpus: &Path, target: &str, input: &[u8]) -> PathBuf {
    let dir = corpus.join(target);
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join(hash(input));
    if let Err(e) = std::fs::write(&path, input) {
        eprintln!("fuzz: cannot save {}: {e}", path.display());
    }
    path
}

/// The first line of a panic payload.
fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    let s = p
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "(no message)".into());
    s.lines().next().unwrap_or("").to_string()
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    match a.as_slice() {
        ["run", target, secs, rest @ ..] if targets::TARGETS.contains(target) => {
            let Ok(secs) = secs.parse::<f64>() else {
                eprintln!("fuzz: SECONDS must be a number, found {secs}");
                return ExitCode::from(2);
            };
            let corpus = rest
                .first()
                .map(PathBuf::from)
                .unwrap_or_else(|| root().join("tests").join("fuzz_corpus"));
            supervise(target, Duration::from_secs_f64(secs), &corpus)
        }
        ["worker", target, millis, state, seed, corpus] => worker(
            target,
            Duration::from_millis(millis.parse().unwrap_or(0)),
            Path::new(state),
            seed.parse().unwrap_or(1),
            Path::new(corpus),
        ),
        ["replay", target, files @ ..] if targets::TARGETS.contains(target) => {
            replay(target, files)
        }
        _ => {
            eprintln!(
                "usage: fuzz run TARGET SECONDS [CORPUS_DIR] | fuzz replay TARGET FILE...\n\
                 targets: {}",
                targets::TARGETS.join(" ")
            );
            ExitCode::from(2)
        }
    }
}

fn replay(target: &str, files: &[&str]) -> ExitCode {
    let s = targets::Scratch::new();
    let mut bad = 0;
    for f in files {
        let Ok(input) = std::fs::read(f) else {
            eprintln!("{f}: cannot read");
            bad += 1;
            continue;
        };
        let t = Instant::now();
        let r = std::panic::catch_unwind(|| targets::run(target, &s, &input));
        let dt = t.elapsed().as_secs_f64();
        match r {
            Ok(Ok(())) => println!("{f}: accepted ({dt:.3} s)"),
            Ok(Err(e)) => println!("{f}: rejected ({dt:.3} s): {e}"),
            Err(p) => {
                println!("{f}: PANIC ({dt:.3} s): {}", panic_text(&*p));
                bad += 1;
            }
        }
    }
    if bad == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}

/// The worker: mutates and runs inputs until `budget` is spent.
fn worker(target: &str, budget: Duration, state: &Path, seed: u64, corpus: &Path) -> ExitCode {
    let Ok(shared) = Shared::open(state) else {
        eprintln!("fuzz worker: cannot map {}", state.display());
        return ExitCode::from(2);
    };
    SHARED.store(
        shared.map.as_ptr() as *mut AtomicU64,
        std::sync::atomic::Ordering::SeqCst,
    );
    // Panics are expected and reported here: no backtrace per input.
    std::panic::set_hook(Box::new(|_| {}));
    let target = target.to_string();
    let corpus = corpus.to_path_buf();
    let t = std::thread::Builder::new()
        .stack_size(STACK)
        .spawn(move || fuzz_loop(&target, budget, shared, seed, &corpus))
        .expect("the fuzz thread");
    match t.join() {
        Ok(()) => ExitCode::SUCCESS,
        Err(_) => ExitCode::FAILURE,
    }
}

fn fuzz_loop(target: &str, budget: Duration, mut shared: Shared, seed: u64, corpus: &Path) {
    let scratch = targets::Scratch::new();
    let seeds = seeds::seeds(target, &root());
    assert!(!seeds.is_empty(), "no seeds for {target}");
    // Inputs the target accepted join the pool (at most this many, the
    // oldest replaced): mutations of valid inputs reach deeper than those
    // of inputs rejected at their first byte.
    const POOL: usize = 512;
    let mut pool: Vec<Vec<u8>> = seeds.clone();
    let mut next_slot = 0;
    let mut r = Rng::new(seed);
    let start = Instant::now();
    let mut first = seeds.into_iter();
    while start.elapsed() < budget {
        // The seeds themselves first, then mutations.
        let input = first.next().unwrap_or_else(|| {
            let mut x = r.pick(&pool).clone();
            let rounds = 1 + r.below(4) + if r.chance(8) { r.below(16) } else { 0 };
            for _ in 0..rounds {
                let other = r.pick(&pool).clone();
                if target == "mesh" && !r.chance(8) {
                    mutate_mesh_part(&mut r, &mut x, &other);
                } else {
                    mutate::mutate_once(&mut r, &mut x, &other);
                }
            }
            x
        });
        shared.put_input(&input);
        shared.set(slot::BUSY, 1);
        let t = Instant::now();
        let out = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            targets::run(target, &scratch, &input)
        }));
        let us = t.elapsed().as_micros() as u64;
        shared.set(slot::BUSY, 0);
        shared.set(slot::EXECS, shared.get(slot::EXECS) + 1);
        if us > shared.get(slot::SLOWEST) {
            shared.set(slot::SLOWEST, us);
            // The slowest input, for a look at what is near a hang.
            if us > 500_000 {
                let slow = std::env::temp_dir().join(format!("cylflow-fuzz-slowest-{target}"));
                let _ = std::fs::write(slow, &input);
            }
        }
        match out {
            Ok(Ok(())) => {
                shared.set(slot::ACCEPTED, shared.get(slot::ACCEPTED) + 1);
                if pool.len() < POOL {
                    pool.push(input);
                } else {
                    let i = POOL / 4 + next_slot % (POOL - POOL / 4);
                    pool[i] = input;
                    next_slot += 1;
                }
            }
            Ok(Err(e)) if e.to_string().trim().is_empty() => {
                let p = save(corpus, target, &input);
                println!(
                    "fuzz: {target}: error without a message, saved {}",
                    p.display()
                );
                shared.set(slot::PANICS, shared.get(slot::PANICS) + 1);
            }
            Ok(Err(_)) => {}
            Err(p) => {
                let path = save(corpus, target, &input);
                println!(
                    "fuzz: {target}: PANIC \"{}\", input saved as {}",
                    panic_text(&*p),
                    path.display()
                );
                shared.set(slot::PANICS, shared.get(slot::PANICS) + 1);
            }
        }
    }
}

/// A mesh input is five files: mutate one of them (or how it is written).
fn mutate_mesh_part(r: &mut Rng, x: &mut Vec<u8>, other: &[u8]) {
    let mut parts: Vec<(u8, Vec<u8>)> = targets::mesh_parts(x)
        .iter()
        .map(|(m, b)| (*m, b.to_vec()))
        .collect();
    let theirs = targets::mesh_parts(other);
    let i = r.below(parts.len());
    match r.below(12) {
        0 => parts[i].0 = r.below(3) as u8,
        1 => parts[i] = (theirs[i].0, theirs[i].1.to_vec()),
        _ => {
            let j = r.below(5);
            mutate::mutate_once(r, &mut parts[i].1, theirs[j].1)
        }
    }
    *x = targets::mesh_input(&parts);
}

/// Totals over the workers of one target.
#[derive(Default)]
struct Totals {
    execs: u64,
    accepted: u64,
    panics: u64,
    hangs: u64,
    crashes: u64,
    slowest_us: u64,
}

fn supervise(target: &str, budget: Duration, corpus: &Path) -> ExitCode {
    let scratch = tempfile::tempdir().expect("a scratch folder");
    let state = scratch.path().join("state");
    let shared = Shared::create(&state).expect("the shared state file");
    let exe = std::env::current_exe().expect("the fuzzer's own path");
    let start = Instant::now();
    let mut tot = Totals::default();
    let mut seed = 0x5eed_u64 ^ (std::process::id() as u64) << 20;
    while start.elapsed() < budget {
        for i in 0..slot::DATA {
            shared.set(i, 0);
        }
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let left = budget.saturating_sub(start.elapsed());
        let stderr_path = scratch.path().join("worker.stderr");
        let stderr = std::fs::File::create(&stderr_path).expect("the worker's stderr file");
        let mut child = Command::new(&exe)
            .args([
                "worker",
                target,
                &left.as_millis().to_string(),
                &state.display().to_string(),
                &seed.to_string(),
                &corpus.display().to_string(),
            ])
            .stdin(Stdio::null())
            .stderr(stderr)
            .spawn()
            .expect("the fuzz worker");
        let (mut seen, mut since) = (u64::MAX, Instant::now());
        let status = loop {
            std::thread::sleep(Duration::from_millis(20));
            if let Some(st) = child.try_wait().expect("the worker's status") {
                break Some(st);
            }
            let execs = shared.get(slot::EXECS);
            if execs != seen {
                (seen, since) = (execs, Instant::now());
            } else if shared.get(slot::BUSY) == 1 && since.elapsed() > HANG {
                let _ = child.kill();
                let _ = child.wait();
                break None;
            }
        };
        tot.execs += shared.get(slot::EXECS);
        tot.accepted += shared.get(slot::ACCEPTED);
        tot.panics += shared.get(slot::PANICS);
        tot.slowest_us = tot.slowest_us.max(shared.get(slot::SLOWEST));
        match status {
            Some(st) if st.success() => {}
            None => {
                let input = shared.input();
                let p = save(corpus, target, &input);
                println!(
                    "fuzz: {target}: HANG (one input ran for more than {} s), input saved as {}",
                    HANG.as_secs(),
                    p.display()
                );
                tot.hangs += 1;
            }
            Some(st) => {
                let input = shared.input();
                let p = save(corpus, target, &input);
                let err = std::fs::read_to_string(&stderr_path).unwrap_or_default();
                let why = match shared.get(slot::OOM) {
                    0 if err.contains("overflowed its stack") => "stack overflow".to_string(),
                    0 => format!(
                        "worker died ({st}): {}",
                        err.lines().last().unwrap_or("no message")
                    ),
                    n => format!("memory blow-up (an allocation of {n} bytes beyond 1 GiB live)"),
                };
                println!(
                    "fuzz: {target}: CRASH, {why}, input saved as {}",
                    p.display()
                );
                tot.crashes += 1;
            }
        }
    }
    let secs = start.elapsed().as_secs_f64();
    println!(
        "fuzz: {target}: {} inputs in {secs:.0} s ({:.0} inputs/s), {} accepted, \
         {} panics, {} hangs, {} crashes, slowest input {:.3} s",
        tot.execs,
        tot.execs as f64 / secs,
        tot.accepted,
        tot.panics,
        tot.hangs,
        tot.crashes,
        tot.slowest_us as f64 * 1e-6
    );
    if tot.panics + tot.hangs + tot.crashes == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
