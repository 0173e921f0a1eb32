//! Unit tests of the engine side against a minimal solver role written here
//! (real shared memory / real files, solver in a second thread). The real
//! solver, cylflowFoam, is exercised by `tests/exchange_coupled.rs`.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use memmap2::{MmapOptions, MmapRaw};

use super::file::{export_name, import_name, write_atomically};
use super::header::{self, Header, IMPORT_PER_CELL, Layout, offsets, status};
use super::*;

fn unique(tag: &str) -> String {
    use std::sync::atomic::AtomicUsize;
    static COUNT: AtomicUsize = AtomicUsize::new(0);
    format!(
        "cylflow_unit_{tag}_{}_{}",
        std::process::id(),
        COUNT.fetch_add(1, Ordering::Relaxed)
    )
}

fn settings(transport: Transport, channel: &str, timeout_ms: u64) -> CouplingSettings {
    CouplingSettings {
        transport,
        channel: channel.into(),
        timeout: Duration::from_millis(timeout_ms),
        ..CouplingSettings::default()
    }
}

/// Cell centres of the fake mesh: (i, 2i, 3i) * 0.1.
fn centre(i: usize) -> [f64; 3] {
    let x = 0.1 * i as f64;
    [x, 2.0 * x, 3.0 * x]
}

/// The export value of array `a`, component `j` of cell `i` at step `s`.
fn export_value(s: u64, a: usize, i: usize, j: usize) -> f64 {
    s as f64 * 1000.0 + a as f64 * 100.0 + i as f64 + 0.1 * j as f64
}

/// The solver role on a shared segment.
struct FakeShm {
    map: MmapRaw,
    name: String,
    n: usize,
}

impl FakeShm {
    fn create(name: &str, n: usize, pid: u32) -> FakeShm {
        let path = PathBuf::from("/dev/shm").join(name);
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(true)
            .open(&path)
            .expect("create shm");
        let layout = Layout::new(n);
        file.set_len(layout.total_bytes() as u64).expect("size shm");
        let map = MmapOptions::new().map_raw(&file).expect("map");
        let mut h = Header::for_segment(n);
        h.version = 0;
        h.solver_status = status::RUNNING;
        h.solver_pid = pid;
        header::set_c_text(&mut h.hostname, &header::hostname());
        h.rho_gas = 1.2;
        h.end_time = 1.0;
        let fake = FakeShm {
            map,
            name: name.into(),
            n,
        };
        fake.bytes(0, 512).copy_from_slice(h.as_bytes());
        let st = fake.doubles(layout.static_offset(), 4 * n);
        for i in 0..n {
            st[3 * i..3 * i + 3].copy_from_slice(&centre(i));
            st[3 * n + i] = 1e-3;
        }
        fake.u32(offsets::VERSION)
            .store(header::VERSION, Ordering::Release);
        fake
    }

    #[allow(clippy::mut_from_ref)]
    fn bytes(&self, off: usize, len: usize) -> &mut [u8] {
        // SAFETY: test-only, in bounds; the protocol keeps the peers apart.
        unsafe { std::slice::from_raw_parts_mut(self.map.as_mut_ptr().add(off), len) }
    }

    #[allow(clippy::mut_from_ref)]
    fn doubles(&self, off: usize, len: usize) -> &mut [f64] {
        // SAFETY: as above, 8-aligned.
        unsafe { std::slice::from_raw_parts_mut(self.map.as_mut_ptr().add(off).cast(), len) }
    }

    fn u64(&self, off: usize) -> &AtomicU64 {
        // SAFETY: aligned header word.
        unsafe { &*self.map.as_ptr().add(off).cast() }
    }

    fn u32(&self, off: usize) -> &AtomicU32 {
        // SAFETY: aligned header word.
        unsafe { &*self.map.as_ptr().add(off).cast() }
    }

    fn export(&self, s: u64) {
        let l = Layout::new(self.n);
        let e = self.doubles(l.export_offset(), 10 * self.n);
        let mut off = 0;
        for (a, arr) in header::EXPORT_ARRAYS.iter().enumerate() {
            for i in 0..self.n {
                for j in 0..arr.width {
                    e[off + arr.width * i + j] = export_value(s, a, i, j);
                }
            }
            off += arr.width * self.n;
        }
        let step = 8 * (s - 1);
        self.bytes(56, 8).copy_from_slice(&step.to_le_bytes());
        self.bytes(64, 8)
            .copy_from_slice(&(0.01 * step as f64).to_le_bytes());
        self.bytes(72, 8).copy_from_slice(&0.01f64.to_le_bytes());
        self.bytes(80, 4).copy_from_slice(&8u32.to_le_bytes());
        self.bytes(96, 8).copy_from_slice(&0.08f64.to_le_bytes());
        self.u64(offsets::SOLVER_SEQ).store(s, Ordering::Release);
    }

    fn wait_import(&self, s: u64) -> Vec<f64> {
        let t = Instant::now();
        while self.u64(offsets::ENGINE_SEQ).load(Ordering::Acquire) != s {
            assert!(t.elapsed() < Duration::from_secs(10), "engine silent");
            std::thread::sleep(Duration::from_micros(50));
        }
        let l = Layout::new(self.n);
        self.doubles(l.import_offset(), IMPORT_PER_CELL * self.n)
            .to_vec()
    }

    fn set_status(&self, st: u32, msg: &str) {
        header::set_c_text(self.bytes(offsets::MESSAGE, header::MESSAGE_BYTES), msg);
        self.u32(offsets::SOLVER_STATUS)
            .store(st, Ordering::Release);
    }

    fn engine_status(&self) -> u32 {
        self.u32(offsets::ENGINE_STATUS).load(Ordering::Acquire)
    }
}

impl Drop for FakeShm {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(PathBuf::from("/dev/shm").join(&self.name));
    }
}

/// What the engine writes for step `s`: alpha = 1 - 0.001 s - 1e-6 i, Ksl =
/// s + i, Us = (s, i, j), sources -(s + i).
fn fill_import(imp: &mut ImportView<'_>, s: u64) {
    let n = imp.alpha.len();
    for i in 0..n {
        imp.alpha[i] = 1.0 - 0.001 * s as f64 - 1e-6 * i as f64;
        imp.ksl[i] = s as f64 + i as f64;
        for j in 0..3 {
            imp.us[3 * i + j] = s as f64 + 10.0 * i as f64 + j as f64;
        }
        imp.ksu[i] = 0.5 * i as f64;
        imp.ksp[i] = -(s as f64);
        imp.eps_su[i] = 0.25 * i as f64;
        imp.eps_sp[i] = -(i as f64);
    }
}

fn check_import(block: &[f64], n: usize, s: u64) {
    for i in 0..n {
        assert_eq!(block[i], 1.0 - 0.001 * s as f64 - 1e-6 * i as f64);
        assert_eq!(block[n + i], s as f64 + i as f64);
        for j in 0..3 {
            assert_eq!(
                block[2 * n + 3 * i + j],
                s as f64 + 10.0 * i as f64 + j as f64
            );
        }
        assert_eq!(block[5 * n + i], 0.5 * i as f64);
        assert_eq!(block[6 * n + i], -(s as f64));
        assert_eq!(block[7 * n + i], 0.25 * i as f64);
        assert_eq!(block[8 * n + i], -(i as f64));
    }
}

fn check_export(exp: &ExportView<'_>, n: usize, s: u64) {
    assert_eq!(exp.info.seq, s);
    assert_eq!(exp.info.step, 8 * (s - 1));
    assert_eq!(exp.info.interval, 8);
    assert_eq!(exp.info.coupling_dt, 0.08);
    let arrays = [exp.u, exp.p, exp.gradp, exp.k, exp.epsilon, exp.nu];
    for (a, (arr, meta)) in arrays.iter().zip(header::EXPORT_ARRAYS.iter()).enumerate() {
        assert_eq!(arr.len(), meta.width * n, "{}", meta.name);
        for i in 0..n {
            for j in 0..meta.width {
                assert_eq!(arr[meta.width * i + j], export_value(s, a, i, j));
            }
        }
    }
}

/// Engine loop used by the round-trip tests: answers until the solver is done.
fn engine_loop(case: &Path, st: &CouplingSettings, n: usize) -> u64 {
    let mut ex = Exchange::connect(case, st).expect("connect");
    assert_eq!(ex.n_cells(), n);
    ex.check_mesh((0..n).map(centre)).expect("same mesh");
    let mut steps = 0;
    while let Some(exp) = ex.wait_export().expect("wait") {
        let s = exp.info.seq;
        check_export(&exp, n, s);
        let (exp2, mut imp) = ex.views().expect("pending");
        assert_eq!(exp2.info.seq, s);
        fill_import(&mut imp, s);
        imp.check().expect("valid import");
        ex.publish_import().expect("publish");
        steps = s;
    }
    ex.finish().expect("finish");
    steps
}

#[test]
fn shm_round_trip_with_a_solver_thread() {
    let name = unique("rt");
    let n = 50;
    let fake = FakeShm::create(&name, n, std::process::id());
    let st = settings(Transport::Shm, &name, 5000);
    let engine = std::thread::spawn(move || engine_loop(Path::new("."), &st, n));
    for s in 1..=5 {
        fake.export(s);
        let block = fake.wait_import(s);
        if s == 1 {
            // The engine found alpha = 1 and zero sources at connect; it
            // overwrote them for step 1.
            assert_eq!(fake.engine_status(), status::RUNNING);
        }
        check_import(&block, n, s);
    }
    fake.set_status(status::DONE, "");
    assert_eq!(engine.join().expect("engine thread"), 5);
    assert_eq!(fake.engine_status(), status::DONE);
}

#[test]
fn shm_import_starts_as_no_particles() {
    let name = unique("init");
    let fake = FakeShm::create(&name, 4, std::process::id());
    // Garbage where the import block will be.
    let l = Layout::new(4);
    fake.doubles(l.import_offset(), 36).fill(f64::NAN);
    let mut ex =
        Exchange::connect(Path::new("."), &settings(Transport::Shm, &name, 2000)).expect("connect");
    let imp = ex.import_mut();
    assert!(imp.alpha.iter().all(|&a| a == 1.0));
    assert!(imp.ksl.iter().chain(imp.us.iter()).all(|&v| v == 0.0));
    imp.check().expect("the no-particle state is valid");
    ex.fail("unit test over");
    assert_eq!(fake.engine_status(), status::ERROR);
    let m: [u8; header::MESSAGE_BYTES] = fake
        .bytes(offsets::MESSAGE, header::MESSAGE_BYTES)
        .try_into()
        .expect("the message field");
    assert_eq!(header::c_text(&m), "unit test over");
}

#[test]
fn never_started_solver_times_out_with_a_clear_message() {
    let st = settings(Transport::Shm, &unique("none"), 300);
    let t = Instant::now();
    let e = Exchange::connect(Path::new("."), &st)
        .err()
        .expect("timeout");
    let el = t.elapsed();
    assert!(matches!(e, Error::Coupling(_)));
    let msg = e.to_string();
    assert!(
        msg.contains(
            "no answer from cylflowFoam within 0.3 s (timeout in constant/couplingProperties)"
        ),
        "{msg}"
    );
    // At most one back-off step (1 ms) beyond the time-out, plus scheduling.
    assert!(
        el >= Duration::from_millis(300) && el < Duration::from_millis(800),
        "{el:?}"
    );

    let dir = std::env::temp_dir().join(unique("nofile"));
    let mut st = settings(Transport::File, "x", 300);
    st.directory = dir.clone();
    let e = Exchange::connect(Path::new("/"), &st)
        .err()
        .expect("timeout");
    assert!(
        e.to_string()
            .contains("no answer from cylflowFoam within 0.3 s"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).expect("clean");
}

/// A pid that is certainly dead: a reaped child.
fn dead_pid() -> u32 {
    let mut c = std::process::Command::new("true").spawn().expect("spawn");
    let pid = c.id();
    c.wait().expect("reap");
    pid
}

#[test]
fn dead_solver_is_detected_and_stale_segments_are_skipped() {
    // A segment whose solver is dead from the start is stale: connect waits
    // for a fresh one and times out naming the stale pid.
    let name = unique("stale");
    let pid = dead_pid();
    let fake = FakeShm::create(&name, 3, pid);
    let e = Exchange::connect(Path::new("."), &settings(Transport::Shm, &name, 200))
        .err()
        .expect("stale");
    assert!(
        e.to_string()
            .contains(&format!("stale segment of dead solver pid {pid}")),
        "{e}"
    );
    drop(fake);

    // A solver that dies after the connect: the wait ends with "peer died"
    // within the 100 ms check interval, long before the 10 s time-out.
    let name = unique("dies");
    let mut child = std::process::Command::new("sleep")
        .arg("30")
        .spawn()
        .expect("spawn");
    let fake = FakeShm::create(&name, 3, child.id());
    let mut ex = Exchange::connect(Path::new("."), &settings(Transport::Shm, &name, 10_000))
        .expect("connect");
    child.kill().expect("kill");
    let t = Instant::now();
    let e = ex.wait_export().expect_err("peer died");
    assert!(
        t.elapsed() < Duration::from_millis(1000),
        "{:?}",
        t.elapsed()
    );
    assert!(e.to_string().contains("peer died"), "{e}");
    // We told the (dead) solver why we stopped.
    assert_eq!(fake.engine_status(), status::ERROR);
    child.wait().expect("reap");
}

#[test]
fn solver_error_and_silence_end_the_wait() {
    let name = unique("err");
    let fake = FakeShm::create(&name, 3, std::process::id());
    let mut ex = Exchange::connect(Path::new("."), &settings(Transport::Shm, &name, 10_000))
        .expect("connect");
    fake.set_status(
        status::ERROR,
        "FOAM FATAL ERROR: imported field Ksl: cell 2",
    );
    let e = ex.wait_export().expect_err("peer error").to_string();
    assert!(e.contains("cylflowFoam failed"), "{e}");
    assert!(e.contains("imported field Ksl: cell 2"), "{e}");
    drop(fake);

    let name = unique("silent");
    let _fake = FakeShm::create(&name, 3, std::process::id());
    let mut ex =
        Exchange::connect(Path::new("."), &settings(Transport::Shm, &name, 300)).expect("connect");
    let t = Instant::now();
    let e = ex.wait_export().expect_err("timeout").to_string();
    assert!(
        t.elapsed() >= Duration::from_millis(300),
        "{:?}",
        t.elapsed()
    );
    assert!(
        t.elapsed() < Duration::from_millis(900),
        "{:?}",
        t.elapsed()
    );
    assert!(e.contains("no answer from cylflowFoam within 0.3 s"), "{e}");
}

#[test]
fn wrong_segment_layout_names_the_field_and_both_values() {
    let name = unique("layout");
    let fake = FakeShm::create(&name, 10, std::process::id());
    // total_bytes off by 8.
    let l = Layout::new(10);
    let bad = (l.total_bytes() + 8) as u64;
    fake.bytes(128, 8).copy_from_slice(&bad.to_le_bytes());
    let e = Exchange::connect(Path::new("."), &settings(Transport::Shm, &name, 1000))
        .err()
        .expect("bad layout")
        .to_string();
    assert!(
        e.contains(&format!(
            "field total_bytes is {bad}, expected {}",
            l.total_bytes()
        )),
        "{e}"
    );
}

#[test]
fn mesh_check_accepts_round_off_and_rejects_a_moved_centre() {
    let name = unique("mesh");
    let n = 20;
    let _fake = FakeShm::create(&name, n, std::process::id());
    let ex =
        Exchange::connect(Path::new("."), &settings(Transport::Shm, &name, 1000)).expect("connect");
    // Bounding-box size 5.7 (z of the last centre): 1e-12 is well inside 1e-9.
    ex.check_mesh((0..n).map(|i| {
        let c = centre(i);
        [c[0] + 1e-12, c[1], c[2]]
    }))
    .expect("round-off");
    let e = ex
        .check_mesh((0..n).map(|i| {
            let c = centre(i);
            if i == 7 { [c[0] + 1e-6, c[1], c[2]] } else { c }
        }))
        .unwrap_err()
        .to_string();
    assert!(e.contains("mesh mismatch at cell 7"), "{e}");
    let e = ex
        .check_mesh((0..n - 1).map(centre))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("n_cells is 20 in cylflowFoam's mesh, expected 19"),
        "{e}"
    );
}

#[test]
fn import_check_names_field_and_cell() {
    let mut block = vec![0.0; 9 * 4];
    block[..4].fill(1.0);
    let imp = super::import_from_block(&mut block, 4);
    imp.ksl[2] = -1.0;
    let e = imp.check().unwrap_err().to_string();
    assert_eq!(
        e,
        "coupling: import field Ksl: cell 2: value -1, expected finite, >= 0"
    );
    imp.ksl[2] = 0.0;
    imp.us[3 + 2] = f64::NAN;
    let e = imp.check().unwrap_err().to_string();
    assert!(e.contains("import field Us: cell 1: value NaN"), "{e}");
}

/// The solver role in file mode.
struct FakeFiles {
    dir: PathBuf,
    n: usize,
}

impl FakeFiles {
    fn create(dir: &Path, n: usize) -> FakeFiles {
        std::fs::create_dir_all(dir).expect("mkdir");
        let mut h = Header::for_file(n, 4);
        h.solver_status = status::RUNNING;
        h.solver_pid = std::process::id();
        header::set_c_text(&mut h.hostname, &header::hostname());
        let mut st = vec![0.0f64; 4 * n];
        for i in 0..n {
            st[3 * i..3 * i + 3].copy_from_slice(&centre(i));
            st[3 * n + i] = 1e-3;
        }
        write_atomically(
            &dir.join("mesh.bin"),
            &[h.as_bytes(), bytemuck::cast_slice(&st)],
        )
        .expect("mesh.bin");
        let f = FakeFiles { dir: dir.into(), n };
        f.status(status::RUNNING, "");
        f
    }

    fn status(&self, st: u32, msg: &str) {
        let mut h = Header::for_file(self.n, 0);
        h.solver_status = st;
        h.solver_pid = std::process::id();
        header::set_c_text(&mut h.hostname, &header::hostname());
        header::set_c_text(&mut h.message, msg);
        write_atomically(&self.dir.join("solver.status"), &[h.as_bytes()]).expect("status");
    }

    fn export(&self, s: u64) {
        let n = self.n;
        let mut h = Header::for_file(n, 10);
        h.solver_seq = s;
        h.step = 8 * (s - 1);
        h.interval = 8;
        h.coupling_dt = 0.08;
        let mut e = vec![0.0f64; 10 * n];
        let mut off = 0;
        for (a, arr) in header::EXPORT_ARRAYS.iter().enumerate() {
            for i in 0..n {
                for j in 0..arr.width {
                    e[off + arr.width * i + j] = export_value(s, a, i, j);
                }
            }
            off += arr.width * n;
        }
        write_atomically(
            &self.dir.join(export_name(s)),
            &[h.as_bytes(), bytemuck::cast_slice(&e)],
        )
        .expect("export");
    }

    fn wait_import(&self, s: u64) -> Vec<f64> {
        let path = self.dir.join(import_name(s));
        let t = Instant::now();
        while !path.exists() {
            assert!(t.elapsed() < Duration::from_secs(10), "engine silent");
            std::thread::sleep(Duration::from_micros(200));
        }
        let bytes = std::fs::read(&path).expect("read import");
        std::fs::remove_file(&path).expect("solver deletes the import");
        let h = Header::from_bytes(&bytes).expect("header");
        h.check_file(
            "import",
            self.n,
            IMPORT_PER_CELL,
            "import_offset",
            h.import_offset,
            bytes.len() as u64,
        )
        .expect("valid import header");
        assert_eq!(h.engine_seq, s);
        bytemuck::pod_collect_to_vec(&bytes[512..])
    }

    fn engine_status(&self) -> u32 {
        let bytes = std::fs::read(self.dir.join("engine.status")).expect("engine.status");
        Header::from_bytes(&bytes).expect("header").engine_status
    }
}

#[test]
fn file_round_trip_with_a_solver_thread() {
    let case = std::env::temp_dir().join(unique("filecase"));
    let n = 30;
    let fake = FakeFiles::create(&case.join("coupling"), n);
    let mut st = settings(Transport::File, "unused", 5000);
    st.directory = PathBuf::from("coupling");
    let c2 = case.clone();
    let engine = std::thread::spawn(move || engine_loop(&c2, &st, n));
    for s in 1..=4 {
        fake.export(s);
        let block = fake.wait_import(s);
        check_import(&block, n, s);
        // The reader of export.<s> deletes export.<s-1>.
        if s > 1 {
            assert!(!case.join("coupling").join(export_name(s - 1)).exists());
        }
    }
    fake.status(status::DONE, "");
    assert_eq!(engine.join().expect("engine thread"), 4);
    assert_eq!(fake.engine_status(), status::DONE);
    // No temporary left behind.
    for e in std::fs::read_dir(case.join("coupling")).expect("dir") {
        let name = e.expect("entry").file_name();
        assert!(!name.to_string_lossy().ends_with(".tmp"), "{name:?}");
    }
    std::fs::remove_dir_all(&case).expect("clean");
}

#[test]
fn file_export_of_the_wrong_size_names_the_field() {
    let case = std::env::temp_dir().join(unique("filebad"));
    let dir = case.join("coupling");
    let fake = FakeFiles::create(&dir, 5);
    let mut st = settings(Transport::File, "unused", 5000);
    st.directory = PathBuf::from("coupling");
    let mut ex = Exchange::connect(&case, &st).expect("connect");
    // A truncated export: header claims 5 cells, the block has 4.
    let h = Header::for_file(5, 10);
    let e = vec![0.0f64; 40];
    write_atomically(
        &dir.join(export_name(1)),
        &[h.as_bytes(), bytemuck::cast_slice(&e)],
    )
    .expect("write");
    let err = ex.wait_export().expect_err("wrong size").to_string();
    assert!(
        err.contains("field total_bytes (file size) is 832, expected 912"),
        "{err}"
    );
    assert_eq!(fake.engine_status(), status::ERROR);
    std::fs::remove_dir_all(&case).expect("clean");
}
