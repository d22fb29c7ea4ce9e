//! Cluster sweeps (docs/sweep.md, "Cluster sweeps"): the emitted Slurm array on a one-node
//! cluster started here (munged, slurmctld, slurmd on localhost, as root) and the emitted GNU
//! parallel job list, each merged and compared byte for byte with a local sweep of the same grid;
//! a task killed half-way and rerun, a deleted chunk named, a corrupted one refused.
//!
//! Needs Debian's `slurm-wlm`, `munge` and `parallel` (`.ci/run` installs them) and root for
//! slurmd; without them it says it skipped, and fails under `CI=true`. Every daemon is stopped
//! by process id when the test ends, passes or panics ([`Cluster`]'s `Drop`).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The grid: 2 scenes × 2 methods × 2 × 2 device points at 64×64, 16 points.
const GRID: [&str; 14] = [
    "--scene",
    "cube,sphere",
    "--size",
    "64x64",
    "--hw",
    "hw/parallel4.json",
    "--method",
    "gouraud,phong",
    "--param",
    "lanes=1,2",
    "--param",
    "fifos.pixel=2,8",
    "--normalize",
    "exact",
];

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_shadesim"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn ok(o: &Output, what: &str) -> String {
    assert!(
        o.status.success(),
        "{what} failed ({}): {}{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("shadesim-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// Skips (prints why) outside CI; fails under `CI=true`.
fn skip(why: &str) {
    if std::env::var("CI").as_deref() == Ok("true") {
        panic!("CI=true and the cluster test cannot run: {why}");
    }
    eprintln!("skipped: {why}");
}

fn find_tool(t: &str) -> Option<PathBuf> {
    let path = std::env::var("PATH").unwrap_or_default();
    let found = path
        .split(':')
        .chain(["/usr/sbin", "/sbin", "/usr/bin"])
        .map(|d| Path::new(d).join(t))
        .find(|p| p.is_file());
    found
}

fn missing(tools: &[&str]) -> Vec<String> {
    tools
        .iter()
        .filter(|t| find_tool(t).is_none())
        .map(|t| t.to_string())
        .collect()
}

/// The reference: a local sweep of the grid, its JSONL and CSV bytes.
fn local_sweep(d: &Path) -> (Vec<u8>, Vec<u8>) {
    let out = d.join("local.jsonl");
    ok(
        &bin()
            .arg("sweep")
            .args(GRID)
            .arg("--out")
            .arg(&out)
            .args(["--threads", "2"])
            .output()
            .expect("runs"),
        "local sweep",
    );
    let j = std::fs::read(&out).expect("local jsonl");
    assert_eq!(
        j.iter().filter(|&&b| b == b'\n').count(),
        17,
        "a header and 16 points"
    );
    (j, std::fs::read(d.join("local.csv")).expect("local csv"))
}

fn emit(dir: &Path, chunk: usize) {
    ok(
        &bin()
            .arg("sweep")
            .args(GRID)
            .arg("--emit-jobs")
            .arg(dir)
            .args(["--chunk", &chunk.to_string()])
            .output()
            .expect("runs"),
        "--emit-jobs",
    );
    for f in [
        "manifest.json",
        "sweep.sbatch",
        "merge.sbatch",
        "submit.sh",
        "jobs.txt",
    ] {
        assert!(dir.join(f).is_file(), "--emit-jobs wrote {f}");
    }
}

fn merge(dir: &Path, out: Option<&Path>) -> Output {
    let mut c = bin();
    c.arg("sweep").arg("--merge").arg(dir);
    if let Some(o) = out {
        c.arg("--out").arg(o);
    }
    c.output().expect("runs")
}

fn merge_refused(dir: &Path, out: &Path) -> String {
    let o = merge(dir, Some(out));
    assert_eq!(o.status.code(), Some(2), "merge refuses");
    assert!(!out.exists(), "a refused merge writes nothing");
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(e.trim_end().lines().count(), 1, "one sentence: {e}");
    e
}

/// GNU parallel on this machine, with one chunk killed half-way first; then a deleted chunk
/// and a corrupted one.
#[test]
fn gnu_parallel_jobs_merge_to_the_bytes_of_a_local_sweep() {
    let m = missing(&["parallel"]);
    if !m.is_empty() {
        return skip(&format!(
            "{} not installed (apt-get install parallel)",
            m.join(", ")
        ));
    }
    let d = tmpdir("parallel-sweep");
    let (local, local_csv) = local_sweep(&d);
    let jobs = d.join("jobs");
    emit(&jobs, 5);
    // A chunk killed after one point: its partial file stays, and is resumed by the job list.
    let o = bin()
        .args(["sweep", "--run-chunk"])
        .arg(&jobs)
        .arg("1")
        .env("SHADESIM_SWEEP_KILL_CHUNK", "1:1")
        .output()
        .expect("runs");
    assert!(!o.status.success(), "the chunk was killed");
    assert!(jobs.join("chunks/chunk-1.partial.jsonl").exists());
    assert!(!jobs.join("chunks/chunk-1.jsonl").exists());
    let e = merge_refused(&jobs, &d.join("early.jsonl"));
    assert!(
        e.contains("chunk 1 is incomplete (1 of 5 points)") && e.contains("--array=0-3"),
        "{e}"
    );

    let list = std::fs::File::open(jobs.join("jobs.txt")).expect("jobs.txt");
    let o = Command::new("parallel")
        .args(["--will-cite", "-j", "2"])
        .stdin(list)
        .output()
        .expect("parallel runs");
    ok(&o, "parallel < jobs.txt");
    ok(&merge(&jobs, None), "merge");
    assert_eq!(
        std::fs::read(jobs.join("sweep.jsonl")).expect("merged"),
        local,
        "GNU parallel's merge equals the local sweep byte for byte"
    );
    assert_eq!(
        std::fs::read(jobs.join("sweep.csv")).expect("csv"),
        local_csv
    );
    assert!(jobs.join("sweep.svg").exists() && jobs.join("sweep.png").exists());
    // Running a finished chunk again leaves it as it is.
    let before = std::fs::read(jobs.join("chunks/chunk-2.jsonl")).expect("chunk");
    let o = bin()
        .args(["sweep", "--run-chunk"])
        .arg(&jobs)
        .arg("2")
        .output()
        .expect("runs");
    assert!(ok(&o, "rerun").contains("already done"));
    assert_eq!(
        std::fs::read(jobs.join("chunks/chunk-2.jsonl")).expect("chunk"),
        before
    );

    // A deleted chunk is named, ready to resubmit.
    std::fs::remove_file(jobs.join("chunks/chunk-3.jsonl")).expect("delete");
    let e = merge_refused(&jobs, &d.join("m1.jsonl"));
    assert!(
        e.contains("chunk 3 is missing") && e.contains("--array=3 "),
        "{e}"
    );
    ok(
        &bin()
            .args(["sweep", "--run-chunk"])
            .arg(&jobs)
            .arg("3")
            .output()
            .expect("runs"),
        "rerun chunk 3",
    );
    // A corrupted chunk (one measurement changed) is refused.
    let c0 = jobs.join("chunks/chunk-0.jsonl");
    let text = std::fs::read_to_string(&c0).expect("chunk 0");
    let at = text.find("\"cycles\":").expect("cycles") + "\"cycles\":".len();
    let mut bad = text.clone().into_bytes();
    bad[at] = if bad[at] == b'9' { b'1' } else { bad[at] + 1 };
    std::fs::write(&c0, &bad).expect("corrupt");
    let e = merge_refused(&jobs, &d.join("m2.jsonl"));
    assert!(
        e.contains("chunk 0")
            && e.contains("does not match the manifest")
            && e.contains("--array=0 "),
        "{e}"
    );
    // So is a chunk of other jobs (a different chunking of the same grid).
    let other = d.join("other");
    emit(&other, 3);
    ok(
        &bin()
            .args(["sweep", "--run-chunk"])
            .arg(&other)
            .arg("0")
            .output()
            .expect("runs"),
        "other chunk",
    );
    std::fs::copy(other.join("chunks/chunk-0.jsonl"), &c0).expect("copy");
    let e = merge_refused(&jobs, &d.join("m3.jsonl"));
    assert!(e.contains("belongs to other jobs"), "{e}");
    // Rerunning the refused chunk repairs it.
    ok(
        &bin()
            .args(["sweep", "--run-chunk"])
            .arg(&jobs)
            .arg("0")
            .output()
            .expect("runs"),
        "rerun chunk 0",
    );
    let out = d.join("final.jsonl");
    ok(&merge(&jobs, Some(&out)), "merge");
    assert_eq!(std::fs::read(&out).expect("merged"), local);
    let _ = std::fs::remove_dir_all(&d);
}

/// Processes this test started carry this variable (inherited by every child, whoever reaps
/// it), so that [`Cluster::stop`] finds them all by pid.
const MARK: &str = "SHADESIM_TEST_CLUSTER";

/// The one-node cluster: the daemons it started, stopped on drop.
struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
    daemons: Vec<(&'static str, Child)>,
}

fn alive(pid: u32) -> bool {
    // A zombie has exited: it holds no resources and is reaped by its parent.
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .map(|s| {
            let state = s.rsplit(')').next().unwrap_or("").trim_start();
            !state.starts_with('Z')
        })
        .unwrap_or(false)
}

fn signal(pid: u32, sig: i32) {
    // SAFETY: kill(2) with a pid this test started; no memory is touched.
    unsafe {
        libc::kill(pid as i32, sig);
    }
}

impl Cluster {
    /// Every live process carrying this cluster's mark, by pid.
    fn marked(&self) -> Vec<u32> {
        let want = format!("{MARK}={}", self.dir.display());
        let me = std::process::id();
        let mut v = Vec::new();
        if let Ok(rd) = std::fs::read_dir("/proc") {
            for e in rd.flatten() {
                let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<u32>().ok()) else {
                    continue;
                };
                if pid == me {
                    continue;
                }
                let Ok(env) = std::fs::read(format!("/proc/{pid}/environ")) else {
                    continue;
                };
                if env.split(|&b| b == 0).any(|kv| kv == want.as_bytes()) && alive(pid) {
                    v.push(pid);
                }
            }
        }
        v
    }

    fn cmd(&self, prog: &str) -> Command {
        let mut c = Command::new(prog);
        c.env("SLURM_CONF", &self.conf)
            .env(MARK, self.dir.display().to_string());
        c
    }

    fn spawn(&mut self, name: &'static str, mut c: Command) {
        let log = std::fs::File::create(self.dir.join(format!("{name}.out"))).expect("log");
        let err = log.try_clone().expect("log");
        let child = c
            .env("SLURM_CONF", &self.conf)
            .env(MARK, self.dir.display().to_string())
            .stdin(Stdio::null())
            .stdout(log)
            .stderr(err)
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {name}: {e}"));
        self.daemons.push((name, child));
    }

    /// Cancels the cluster's jobs, stops the daemons (slurmd, slurmctld, munged: TERM, then
    /// KILL after 10 s), then kills anything left that carries the mark (job steps outlive
    /// slurmd by design). Returns what it had to kill by force.
    fn stop(&mut self) -> Vec<String> {
        let mut forced = Vec::new();
        if self.daemons.iter().any(|(n, _)| *n == "slurmctld") {
            let _ = self
                .cmd("scancel")
                .args(["--user", "root"])
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .status();
        }
        while let Some((name, mut child)) = self.daemons.pop() {
            signal(child.id(), libc::SIGTERM);
            let t0 = Instant::now();
            while child.try_wait().ok().flatten().is_none() {
                if t0.elapsed() > Duration::from_secs(10) {
                    forced.push(format!("{name} ({})", child.id()));
                    let _ = child.kill();
                    let _ = child.wait();
                    break;
                }
                std::thread::sleep(Duration::from_millis(50));
            }
        }
        for _ in 0..50 {
            let left = self.marked();
            if left.is_empty() {
                break;
            }
            for pid in left {
                forced.push(format!("pid {pid}"));
                signal(pid, libc::SIGKILL);
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        forced
    }

    /// Starts munged, slurmctld and slurmd in `dir`, and waits for the node to be idle.
    fn start(dir: &Path) -> Result<Cluster, String> {
        let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
            .map_err(|e| format!("cannot read the host name: {e}"))?;
        let host = host
            .trim()
            .split('.')
            .next()
            .unwrap_or("localhost")
            .to_string();
        let conf = dir.join("slurm.conf");
        let mut c = Cluster {
            dir: dir.to_path_buf(),
            conf: conf.clone(),
            daemons: Vec::new(),
        };
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o755))
            .map_err(|e| e.to_string())?;
        for sub in ["state", "spool"] {
            std::fs::create_dir_all(dir.join(sub)).map_err(|e| e.to_string())?;
        }
        // munge: a fresh key, its own socket.
        let key = dir.join("munge.key");
        let mut bytes = vec![0u8; 1024];
        use std::io::Read;
        std::fs::File::open("/dev/urandom")
            .and_then(|mut f| f.read_exact(&mut bytes))
            .map_err(|e| format!("/dev/urandom: {e}"))?;
        std::fs::write(&key, &bytes).map_err(|e| e.to_string())?;
        std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o400))
            .map_err(|e| e.to_string())?;
        let sock = dir.join("munge.sock");
        let mut m = Command::new(find_tool("munged").ok_or("munged not found")?);
        m.arg("--foreground")
            .arg("--force")
            .arg(format!("--socket={}", sock.display()))
            .arg(format!("--key-file={}", key.display()))
            .arg(format!("--log-file={}", dir.join("munged.log").display()))
            .arg(format!("--pid-file={}", dir.join("munged.pid").display()))
            .arg(format!("--seed-file={}", dir.join("munged.seed").display()));
        c.spawn("munged", m);
        let t0 = Instant::now();
        while !sock.exists() {
            if t0.elapsed() > Duration::from_secs(20) {
                return Err(format!(
                    "munged did not create its socket: {}",
                    std::fs::read_to_string(dir.join("munged.out")).unwrap_or_default()
                ));
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        // Two free ports, chosen by the kernel.
        let ports: Vec<u16> = {
            let a = std::net::TcpListener::bind("127.0.0.1:0").map_err(|e| e.to_string())?;
            let b = std::net::TcpListener::bind("127.0.0.1:0").map_err(|e| e.to_string())?;
            vec![
                a.local_addr().map_err(|e| e.to_string())?.port(),
                b.local_addr().map_err(|e| e.to_string())?.port(),
            ]
        };
        // The node as slurmd sees it (CPUs, sockets, memory), on the loopback address.
        let probe = Command::new(find_tool("slurmd").ok_or("slurmd not found")?)
            .arg("-C")
            .output()
            .map_err(|e| format!("slurmd -C: {e}"))?;
        let node = String::from_utf8_lossy(&probe.stdout)
            .lines()
            .next()
            .unwrap_or("")
            .to_string();
        if !node.starts_with("NodeName=") {
            return Err(format!("slurmd -C printed no node line: {node}"));
        }
        let node = node.replacen(
            &node.split_whitespace().next().unwrap_or("").to_string(),
            &format!("NodeName={host}"),
            1,
        );
        let plugstack = dir.join("plugstack.conf");
        std::fs::write(&plugstack, "").map_err(|e| e.to_string())?;
        let d = dir.display();
        // No cgroups (a container may not delegate them): Linux process tracking, no task
        // plugin, no accounting.
        let text = format!(
            "ClusterName=shadesimtest\n\
             SlurmctldHost={host}(127.0.0.1)\n\
             SlurmctldPort={p0}\n\
             SlurmdPort={p1}\n\
             AuthType=auth/munge\n\
             AuthInfo=socket={sock}\n\
             CredType=cred/munge\n\
             SlurmUser=root\n\
             SlurmdUser=root\n\
             StateSaveLocation={d}/state\n\
             SlurmdSpoolDir={d}/spool\n\
             SlurmctldPidFile={d}/slurmctld.pid\n\
             SlurmdPidFile={d}/slurmd.pid\n\
             SlurmctldLogFile={d}/slurmctld.log\n\
             SlurmdLogFile={d}/slurmd.log\n\
             PlugStackConfig={plug}\n\
             MailProg=/bin/true\n\
             ProctrackType=proctrack/linuxproc\n\
             TaskPlugin=task/none\n\
             JobAcctGatherType=jobacct_gather/none\n\
             AccountingStorageType=accounting_storage/none\n\
             JobCompType=jobcomp/none\n\
             MpiDefault=none\n\
             SchedulerType=sched/backfill\n\
             SchedulerParameters=sched_interval=2,bf_interval=1\n\
             SelectType=select/cons_tres\n\
             SelectTypeParameters=CR_Core\n\
             ReturnToService=2\n\
             InactiveLimit=0\n\
             KillWait=5\n\
             MinJobAge=600\n\
             {node} NodeAddr=127.0.0.1 State=UNKNOWN\n\
             PartitionName=test Nodes={host} Default=YES MaxTime=INFINITE State=UP\n",
            p0 = ports[0],
            p1 = ports[1],
            sock = sock.display(),
            plug = plugstack.display(),
        );
        std::fs::write(&conf, text).map_err(|e| e.to_string())?;
        let mut ctld = Command::new(find_tool("slurmctld").ok_or("slurmctld not found")?);
        ctld.args(["-D", "-i", "-f"]).arg(&conf);
        c.spawn("slurmctld", ctld);
        let mut sd = Command::new(find_tool("slurmd").ok_or("slurmd not found")?);
        sd.args(["-D", "-f"]).arg(&conf).args(["-N", &host]);
        c.spawn("slurmd", sd);
        let t0 = Instant::now();
        loop {
            let o = c
                .cmd("sinfo")
                .args(["-h", "-o", "%T"])
                .output()
                .map_err(|e| format!("sinfo: {e}"))?;
            let state = String::from_utf8_lossy(&o.stdout).trim().to_string();
            if state == "idle" {
                return Ok(c);
            }
            if t0.elapsed() > Duration::from_secs(60) {
                let log = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap_or_default();
                return Err(format!(
                    "the node did not become idle in 60 s (state `{state}`); slurmctld: {}; slurmd: {}",
                    log("slurmctld.out"),
                    log("slurmd.out")
                ));
            }
            std::thread::sleep(Duration::from_millis(250));
        }
    }

    /// Runs `DIR/submit.sh` with extra sbatch arguments and environment; returns the job ids.
    fn submit(&self, jobs: &Path, args: &[&str], env: &[(&str, &str)]) -> (String, String) {
        let mut c = self.cmd("bash");
        c.arg(jobs.join("submit.sh")).args(args);
        for (k, v) in env {
            c.env(k, v);
        }
        let out = ok(&c.output().expect("submit.sh runs"), "submit.sh");
        // "array job N, merge job M"
        let ids: Vec<String> = out
            .split(|c: char| !c.is_ascii_digit())
            .filter(|s| !s.is_empty())
            .map(str::to_string)
            .collect();
        assert_eq!(ids.len(), 2, "submit.sh names two jobs: {out}");
        (ids[0].clone(), ids[1].clone())
    }

    /// Waits until the queue is empty (every task and the merge finished or were cancelled).
    fn wait_idle(&self) {
        let t0 = Instant::now();
        loop {
            let o = self
                .cmd("squeue")
                .args(["-h", "-o", "%i %T %r"])
                .output()
                .expect("squeue");
            let q = String::from_utf8_lossy(&o.stdout).trim().to_string();
            if q.is_empty() {
                return;
            }
            assert!(
                t0.elapsed() < Duration::from_secs(300),
                "jobs still queued after 300 s: {q}"
            );
            std::thread::sleep(Duration::from_millis(500));
        }
    }

    fn job_state(&self, id: &str) -> String {
        let o = self
            .cmd("scontrol")
            .args(["show", "job", id])
            .output()
            .expect("scontrol");
        let s = String::from_utf8_lossy(&o.stdout);
        s.split_whitespace()
            .find_map(|w| w.strip_prefix("JobState="))
            .unwrap_or("")
            .to_string()
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let forced = self.stop();
        if !forced.is_empty() {
            eprintln!("cluster test: killed by force: {}", forced.join(", "));
        }
    }
}

#[test]
fn a_slurm_array_on_a_one_node_cluster_merges_to_the_bytes_of_a_local_sweep() {
    let m = missing(&[
        "munged",
        "slurmctld",
        "slurmd",
        "sbatch",
        "squeue",
        "sinfo",
        "scancel",
        "scontrol",
    ]);
    if !m.is_empty() {
        return skip(&format!(
            "{} not installed (apt-get install slurm-wlm munge)",
            m.join(", ")
        ));
    }
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        return skip("slurmd runs jobs as their user and must be started as root");
    }
    let d = tmpdir("slurm-sweep");
    let (local, local_csv) = local_sweep(&d);
    let jobs = d.join("jobs");
    emit(&jobs, 3);
    let sbatch = std::fs::read_to_string(jobs.join("sweep.sbatch")).expect("sbatch");
    assert!(sbatch.contains("#SBATCH --array=0-5"), "{sbatch}");

    let cluster_dir = d.join("cluster");
    std::fs::create_dir_all(&cluster_dir).expect("dir");
    let mut cluster = match Cluster::start(&cluster_dir) {
        Ok(c) => c,
        Err(e) => panic!("cannot start the one-node cluster: {e}"),
    };

    // First submission: task 2 dies after writing one point (SIGKILL, as a node failure).
    let (array, merge_job) = cluster.submit(&jobs, &[], &[("SHADESIM_SWEEP_KILL_CHUNK", "2:1")]);
    cluster.wait_idle();
    assert_eq!(cluster.job_state(&format!("{array}_2")), "FAILED");
    assert_eq!(cluster.job_state(&format!("{array}_1")), "COMPLETED");
    assert_eq!(
        cluster.job_state(&merge_job),
        "CANCELLED",
        "the afterok merge does not run after a failed task"
    );
    assert!(!jobs.join("sweep.jsonl").exists());
    let e = merge_refused(&jobs, &d.join("early.jsonl"));
    assert!(
        e.contains("chunk 2 is incomplete (1 of 3 points)") && e.contains("--array=2 "),
        "{e}"
    );

    // Resubmit the task merge named; the merge job runs after it.
    let (_, merge_job) = cluster.submit(&jobs, &["--array=2"], &[]);
    cluster.wait_idle();
    assert_eq!(cluster.job_state(&merge_job), "COMPLETED");
    let merged = std::fs::read(jobs.join("sweep.jsonl")).expect("the merge job wrote it");
    assert_eq!(
        merged, local,
        "the Slurm array's merge equals the local sweep byte for byte"
    );
    assert_eq!(
        std::fs::read(jobs.join("sweep.csv")).expect("csv"),
        local_csv
    );
    assert!(jobs.join("sweep.png").exists());
    for k in 0..6 {
        assert!(
            jobs.join(format!("logs/chunk-{k}.out")).exists(),
            "per-chunk log {k}"
        );
    }

    let forced = cluster.stop();
    assert!(
        forced.is_empty(),
        "every daemon stopped when asked: {forced:?}"
    );
    assert!(cluster.marked().is_empty(), "nothing left running");
    drop(cluster);
    let _ = std::fs::remove_dir_all(&d);
}
