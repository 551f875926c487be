//! What the tests share: the guards that keep them apart in one process, the built programs
//! (`herd`, the stage binaries and the runtime's test node, brought up to date once with
//! the same profile), running `herd run` with a time limit, the in-process reference
//! trajectory, and the host's iceoryx2 files.
#![allow(dead_code)]

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::{OnceLock, RwLock, RwLockReadGuard, RwLockWriteGuard};
use std::time::{Duration, Instant};

use herding_policy::choice::Strategy;
use herding_runtime::supervisor::RunFootprint;
use herding_services::constellation::Constellation;
use herding_services::trajectory::{header, row};

/// Taken by every test: exclusively ([`exclusive`]) or shared ([`shared`]).
static ALONE: RwLock<()> = RwLock::new(());

/// The guard of a test that must run alone in the process: it starts processes, uses
/// iceoryx2 (whose files on the host it checks before and after), measures time against
/// deadlines, or keeps the cores busy. Hold it for the whole test.
pub fn exclusive() -> RwLockWriteGuard<'static, ()> {
    ALONE.write().unwrap_or_else(|e| e.into_inner())
}

/// The guard of a light in-process test, which may run beside other light ones.
pub fn shared() -> RwLockReadGuard<'static, ()> {
    ALONE.read().unwrap_or_else(|e| e.into_inner())
}

/// The target folder of this profile (the test executable lives in `<dir>/deps`).
fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    exe.parent().and_then(Path::parent).expect("target/<profile>/deps/<test>").to_path_buf()
}

/// Builds `herd`, the stage programs and the runtime's test node once (same profile as
/// the tests) and returns the folder holding them.
pub fn programs() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = profile_dir();
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let mut build = Command::new(cargo);
        // `--workspace --bins --tests` resolves features as `cargo test --workspace` does, so under
        // it this is a no-op (the binaries are built already) instead of a second build of
        // the dependencies with another feature set.
        build.current_dir(&workspace).args(["build", "-q", "--workspace", "--bins", "--tests"]);
        if dir.file_name().is_some_and(|n| n == "release") {
            build.arg("--release");
        }
        let status = build.status().expect("cargo runs");
        assert!(status.success(), "building herd and the stage programs failed");
        assert!(dir.join("herd").is_file(), "no herd in {}", dir.display());
        dir
    })
}

/// The `herd` program.
pub fn herd_program() -> PathBuf {
    programs().join("herd")
}

/// `herd` with `args` (any command) to its end, from the test's working folder.
pub fn herd_cli(args: &[&str]) -> Output {
    Command::new(herd_program()).args(args).output().expect("the herd binary runs")
}

/// A fresh output folder for one run.
pub fn out_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("herd-e2e-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `herd run` with `args` (not yet waited for).
pub fn spawn_herd(args: &[&str]) -> Child {
    Command::new(herd_program())
        .arg("run")
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("herd starts")
}

/// Waits for `child` at most `limit` (killing it after), returning its output.
pub fn wait_limited(mut child: Child, limit: Duration) -> Output {
    let start = Instant::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            return child.wait_with_output().expect("output");
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let out = child.wait_with_output().expect("output");
            panic!(
                "herd run took longer than {limit:?}\nstdout:\n{}\nstderr:\n{}",
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Runs `herd run` with `args` to its end (at most 120 s).
pub fn herd(args: &[&str]) -> Output {
    wait_limited(spawn_herd(args), Duration::from_secs(120))
}

/// Runs `herd run ... --out <out>` and expects exit code `code`; returns summary.json.
pub fn herd_summary(args: &[&str], out: &Path, code: i32) -> serde_json::Value {
    let mut all: Vec<&str> = args.to_vec();
    let out_text = out.display().to_string();
    all.extend(["--out", &out_text]);
    let output = herd(&all);
    assert_eq!(
        output.status.code(),
        Some(code),
        "herd run {all:?}\nstdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    let text = std::fs::read_to_string(out.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("summary.json parses")
}

/// The in-process World's trajectory rows (with the header) for the embedded
/// constellation with `seed`, `steps` steps at most, the constellation's strategy (the
/// shipped policy), perfect links.
pub fn in_process_trajectory(seed: u64, steps: u32) -> String {
    let mut c = Constellation::default_embedded();
    c.seed = seed;
    in_process_trajectory_of(&c, steps)
}

/// The in-process twin of the constellation `c` (its mission, World options and strategy,
/// its faults replayed: defender kills, packet and broadcast loss, link delays): its
/// trajectory rows with the header, `steps` steps at most.
pub fn in_process_trajectory_of(c: &Constellation, steps: u32) -> String {
    let mission = c.mission().unwrap();
    let plan = mission.in_process_plan(Strategy::load(c.strategy, c.model.as_deref()).unwrap());
    let dt = mission.context.model.dt;
    let mut text = header(mission.defenders(), mission.attackers()) + "\n";
    plan.run(c.seed, |record| {
        if record.step <= steps {
            text.push_str(&row(record, dt));
            text.push('\n');
        }
    })
    .unwrap();
    text
}

/// Checks that a run's trajectory rows `run` are the in-process rows `reference`, line by
/// line (as far as both go), naming the first line that differs.
pub fn assert_same_rows(run: &str, reference: &str, what: &str) {
    for (k, (a, b)) in run.lines().zip(reference.lines()).enumerate() {
        assert_eq!(a, b, "{what}: line {k} differs (the run first, in-process second)");
    }
}

/// Every iceoryx2 file on the host: `/dev/shm/iox2_*` except the host-wide global_mgmt
/// file, and every file under `/tmp/iceoryx2`.
pub fn iceoryx2_files() -> BTreeSet<PathBuf> {
    let mut files = BTreeSet::new();
    if let Ok(entries) = std::fs::read_dir("/dev/shm") {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if name.starts_with("iox2_") && !name.ends_with("global_mgmt") {
                files.insert(e.path());
            }
        }
    }
    let mut stack = vec![PathBuf::from("/tmp/iceoryx2")];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        for e in entries.flatten() {
            match e.file_type() {
                Ok(t) if t.is_dir() => stack.push(e.path()),
                Ok(_) => {
                    files.insert(e.path());
                }
                Err(_) => {}
            }
        }
    }
    files
}

/// The iceoryx2 files that exist now, did not exist in `before`, and belong to nothing
/// alive on the host ([`RunFootprint::collect_live`]): the leftovers of runs that have
/// ended. The files of live nodes and services (another constellation, another user of
/// iceoryx2) are not counted (issue 19.9: the check used to fail beside a soak).
pub fn new_iceoryx2_leftovers(before: &BTreeSet<PathBuf>) -> Vec<PathBuf> {
    let live = RunFootprint::collect_live();
    iceoryx2_files().difference(before).filter(|f| !live.owns(f)).cloned().collect()
}

/// Asserts that no run left iceoryx2 files behind ([`new_iceoryx2_leftovers`]); a run
/// beside this one that is ending now gets a few seconds to remove its own.
pub fn assert_no_new_iceoryx2_files(before: &BTreeSet<PathBuf>) {
    let mut left = new_iceoryx2_leftovers(before);
    for _ in 0..6 {
        if left.is_empty() {
            return;
        }
        std::thread::sleep(Duration::from_millis(500));
        left = new_iceoryx2_leftovers(before);
    }
    assert!(left.is_empty(), "shared-memory files remain after the run: {left:?}");
}

/// Writes the embedded default constellation plus `extra` TOML (e.g. `[[fault]]`
/// tables) as `dir/constellation-in.toml` and returns its path as text.
pub fn constellation_with(dir: &Path, extra: &str) -> String {
    let path = dir.join("constellation-in.toml");
    let text = format!("{}\n{extra}\n", herding_services::constellation::DEFAULT_CONSTELLATION);
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

/// Every live (not zombie) process with its arguments, program first.
pub fn live_processes() -> Vec<(i32, Vec<String>)> {
    let mut processes = Vec::new();
    let Ok(entries) = std::fs::read_dir("/proc") else { return processes };
    for e in entries.flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<i32>() else { continue };
        let Ok(cmdline) = std::fs::read(e.path().join("cmdline")) else { continue };
        let stat = std::fs::read_to_string(e.path().join("stat")).unwrap_or_default();
        let zombie = stat.rsplit(')').next().is_some_and(|rest| rest.trim_start().starts_with('Z'));
        if !zombie {
            let args = cmdline.split(|&b| b == 0).map(|a| String::from_utf8_lossy(a).into_owned()).collect();
            processes.push((pid, args));
        }
    }
    processes
}

/// Pids of live processes whose command line mentions `needle` (e.g. a run's folder).
pub fn processes_mentioning(needle: &str) -> Vec<i32> {
    live_processes().into_iter().filter(|(_, args)| args.join("\0").contains(needle)).map(|(pid, _)| pid).collect()
}

/// Waits until `path` has at least `lines` lines (at most `limit`).
pub fn wait_for_lines(path: &Path, lines: usize, limit: Duration) {
    let start = Instant::now();
    while start.elapsed() < limit {
        if std::fs::read_to_string(path).is_ok_and(|t| t.lines().count() >= lines) {
            return;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    panic!("{} did not reach {lines} lines within {limit:?}", path.display());
}

/// Waits until no process mentions `needle` (at most `limit`); returns whether so.
pub fn wait_until_no_process_mentions(needle: &str, limit: Duration) -> bool {
    let start = Instant::now();
    while start.elapsed() < limit {
        if processes_mentioning(needle).is_empty() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    false
}

/// Sends `signal` to `pid`.
pub fn signal(pid: u32, signal: i32) {
    // SAFETY: kill(2) on a child we started.
    unsafe { libc::kill(pid as i32, signal) };
}
