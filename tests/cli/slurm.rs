//! The Slurm array script of docs/cluster.md, run for real: a one-node Slurm
//! (munged, slurmctld, slurmd from Debian's `slurm-wlm` and `munge`) is started on
//! this host with a generated configuration in a temporary folder, the script is
//! submitted as it stands in the document as a 4-task array, and its frames must
//! equal a single-machine run byte for byte. The daemons are stopped by their pid
//! files whatever happens, also when the test fails.
//!
//! It needs root (slurmd runs jobs as their user) and the two packages, which
//! `scripts/dev` installs; without either it fails, saying which is missing and
//! what to run. It never installs anything itself.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

const PACKAGES: [&str; 2] = ["slurm-wlm", "munge"];
const DAEMONS: [&str; 3] = ["/usr/sbin/munged", "/usr/sbin/slurmctld", "/usr/sbin/slurmd"];
/// How long the array may take, queueing included.
const ARRAY_BOUND: Duration = Duration::from_secs(90);

fn run(program: &str, args: &[&str]) -> Output {
    Command::new(program).args(args).output().unwrap_or_else(|e| panic!("{program}: {e}"))
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn is_root() -> bool {
    Command::new("id").arg("-u").output().is_ok_and(|o| text(&o.stdout).trim() == "0")
}

/// The daemons that are not installed.
fn missing_daemons() -> Vec<&'static str> {
    DAEMONS.into_iter().filter(|d| !Path::new(d).exists()).collect()
}

/// Stops the daemons whose pid files it holds, when dropped (also on a panic).
struct Daemons {
    pid_files: Vec<PathBuf>,
}

impl Drop for Daemons {
    fn drop(&mut self) {
        // The last started first: slurmd, slurmctld, munged.
        for file in self.pid_files.iter().rev() {
            let Some(pid) = std::fs::read_to_string(file).ok().and_then(|p| p.trim().parse::<u32>().ok()) else {
                continue;
            };
            let _ = run("kill", &["-TERM", &pid.to_string()]);
            let start = Instant::now();
            while running(pid) && start.elapsed() < Duration::from_secs(10) {
                std::thread::sleep(Duration::from_millis(20));
            }
            if running(pid) {
                let _ = run("kill", &["-KILL", &pid.to_string()]);
            }
        }
    }
}

/// Whether `pid` is alive (a zombie is not).
fn running(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .is_ok_and(|s| s.rsplit_once(") ").is_some_and(|(_, rest)| !rest.starts_with('Z')))
}

/// A TCP port that was free a moment ago.
fn free_port() -> u16 {
    std::net::TcpListener::bind("0.0.0.0:0").unwrap().local_addr().unwrap().port()
}

fn wait_for(what: &str, bound: Duration, mut ready: impl FnMut() -> bool) {
    let start = Instant::now();
    while !ready() {
        assert!(start.elapsed() < bound, "{what} within {bound:?}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The bash block after the marker in docs/cluster.md.
fn documented_script() -> String {
    let doc = std::fs::read_to_string("docs/cluster.md").unwrap();
    let (_, after) = doc.split_once("<!-- tests/cli/slurm.rs submits the next bash block -->").expect("the marker");
    let (_, block) = after.split_once("```bash\n").expect("a bash block after the marker");
    block.split_once("```").expect("the end of the block").0.to_string()
}

/// The files of `dir` (not below it), name → bytes.
fn tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            continue;
        }
        out.insert(p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap());
    }
    out
}

const JOB: &str =
    "scene = \"s.toml\"\nset = [\"width=32\", \"height=24\"]\nconventions = [\"surface-local\", \"eye\"]\n\
                   frames = 9\noutput = \"frames/\"\n";

#[test]
fn the_documented_slurm_array_renders_the_bytes_of_a_single_machine_run() {
    assert!(is_root(), "the Slurm test starts slurmd, which needs root: run the suite as root (scripts/dev test)");
    let missing = missing_daemons();
    assert!(
        missing.is_empty(),
        "the Slurm test needs {} ({} missing): scripts/dev test installs them",
        PACKAGES.join(" and "),
        missing.join(", ")
    );
    let started = Instant::now();
    let dir = tempfile::Builder::new().prefix("bumpmap-slurm-").tempdir().unwrap();
    let d = dir.path();
    for sub in ["munge", "state", "spool", "work"] {
        std::fs::create_dir(d.join(sub)).unwrap();
    }
    let mut daemons = Daemons { pid_files: Vec::new() };

    // munged, with a fresh key, on its own socket.
    let mut key = vec![0u8; 1024];
    std::fs::File::open("/dev/urandom").unwrap().read_exact(&mut key).unwrap();
    let key_file = d.join("munge/munge.key");
    std::fs::write(&key_file, &key).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&key_file, std::fs::Permissions::from_mode(0o400)).unwrap();
    std::fs::set_permissions(d.join("munge"), std::fs::Permissions::from_mode(0o711)).unwrap();
    let socket = d.join("munge/socket");
    daemons.pid_files.push(d.join("munge/pid"));
    let path = |p: &str| d.join(p).display().to_string();
    let o = run(
        DAEMONS[0],
        &[
            "--force",
            &format!("--socket={}", socket.display()),
            &format!("--key-file={}", key_file.display()),
            &format!("--log-file={}", path("munge/log")),
            &format!("--pid-file={}", path("munge/pid")),
            &format!("--seed-file={}", path("munge/seed")),
        ],
    );
    assert!(o.status.success(), "munged: {}", text(&o.stderr));

    // A one-node cluster on this host: the node's real CPUs and most of its memory.
    let host = text(&run("hostname", &["-s"]).stdout).trim().to_string();
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let meminfo = std::fs::read_to_string("/proc/meminfo").unwrap();
    let mem_kb: u64 = meminfo
        .lines()
        .find_map(|l| l.strip_prefix("MemTotal:"))
        .unwrap()
        .trim()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let conf = d.join("slurm.conf");
    std::fs::write(
        &conf,
        format!(
            "ClusterName=bumpmaptest\nSlurmctldHost={host}(127.0.0.1)\nSlurmctldPort={}\nSlurmdPort={}\n\
             AuthType=auth/munge\nAuthInfo=socket={}\nCredType=cred/munge\nSlurmUser=root\nSlurmdUser=root\n\
             StateSaveLocation={}\nSlurmdSpoolDir={}\nSlurmctldPidFile={}\nSlurmdPidFile={}\n\
             SlurmctldLogFile={}\nSlurmdLogFile={}\nProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n\
             SelectType=select/cons_tres\nSelectTypeParameters=CR_CPU\nReturnToService=2\nMpiDefault=none\n\
             JobAcctGatherType=jobacct_gather/none\nAccountingStorageType=accounting_storage/none\n\
             SchedulerType=sched/builtin\nSchedulerParameters=batch_sched_delay=0,sched_min_interval=0\nMinJobAge=300\nKillWait=5\nInactiveLimit=0\n\
             NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} RealMemory={} State=UNKNOWN\n\
             PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP\n",
            free_port(),
            free_port(),
            socket.display(),
            path("state"),
            path("spool"),
            path("slurmctld.pid"),
            path("slurmd.pid"),
            path("slurmctld.log"),
            path("slurmd.log"),
            mem_kb / 1024 * 9 / 10,
        ),
    )
    .unwrap();
    let conf = conf.display().to_string();
    for (daemon, pid) in [(DAEMONS[1], "slurmctld.pid"), (DAEMONS[2], "slurmd.pid")] {
        daemons.pid_files.push(d.join(pid));
        let o = run(daemon, &["-f", &conf]);
        assert!(o.status.success(), "{daemon}: {}", text(&o.stderr));
    }
    let slurm =
        |program: &str, args: &[&str]| Command::new(program).args(args).env("SLURM_CONF", &conf).output().unwrap();
    wait_for("the node to be idle", Duration::from_secs(30), || {
        text(&slurm("sinfo", &["-h", "-o", "%T"]).stdout).trim() == "idle"
    });

    // The job, and the documented script submitted as it stands, its tasks on one
    // core each so that two run at once into the same folder.
    let work = d.join("work");
    std::fs::write(work.join("s.toml"), bumpmap::scene::DEFAULT_SCENE_TOML).unwrap();
    std::fs::write(work.join("job.toml"), JOB).unwrap();
    std::fs::write(work.join("render.sbatch"), documented_script()).unwrap();
    let bin = Path::new(env!("CARGO_BIN_EXE_bumpmap")).parent().unwrap().display().to_string();
    let mut sbatch = Command::new("sbatch");
    sbatch
        .args(["--parsable", "--cpus-per-task=1", "--chdir", &work.display().to_string(), "render.sbatch"])
        .current_dir(&work)
        .env("SLURM_CONF", &conf)
        .env("PATH", format!("{bin}:{}", std::env::var("PATH").unwrap_or_default()))
        .env("JOB", "job.toml")
        .env("BUMPMAP_VALIDATE", "1");
    for v in [
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_COUNT",
        "SLURM_ARRAY_TASK_MIN",
        "JOB_COMPLETION_INDEX",
        "BUMPMAP_SHARDS",
    ] {
        sbatch.env_remove(v);
    }
    let o = sbatch.output().unwrap();
    assert!(o.status.success(), "sbatch: {}", text(&o.stderr));
    let array = text(&o.stdout).trim().to_string();
    let submitted = Instant::now();
    let logs = || {
        let mut all = String::new();
        for f in ["slurmctld.log", "slurmd.log"] {
            all += &format!("--- {f}\n{}\n", std::fs::read_to_string(d.join(f)).unwrap_or_default());
        }
        for (name, bytes) in tree(&work).into_iter().filter(|(n, _)| n.ends_with(".log")) {
            all += &format!("--- {name}\n{}\n", text(&bytes));
        }
        all
    };
    while !text(&slurm("squeue", &["-h", "-j", &array]).stdout).trim().is_empty() {
        assert!(submitted.elapsed() < ARRAY_BOUND, "the array did not finish within {ARRAY_BOUND:?}\n{}", logs());
        std::thread::sleep(Duration::from_millis(100));
    }
    let array_time = submitted.elapsed();
    let jobs = text(&slurm("scontrol", &["show", "job", "-o", &array]).stdout);
    let tasks: Vec<&str> = jobs.lines().filter(|l| l.contains("ArrayTaskId=")).collect();
    assert_eq!(tasks.len(), 4, "4 tasks:\n{jobs}");
    for t in &tasks {
        assert!(t.contains("JobState=COMPLETED") && t.contains("ExitCode=0:0"), "{t}\n{}", logs());
    }
    let logs_by_task: BTreeMap<String, String> =
        tree(&work).into_iter().filter(|(n, _)| n.ends_with(".log")).map(|(n, b)| (n, text(&b))).collect();
    assert_eq!(logs_by_task.len(), 4, "one log per task: {:?}", logs_by_task.keys());
    for (i, log) in logs_by_task.values().enumerate() {
        assert!(log.contains(&format!("shard {i}/4: ")), "task {i}'s final line names its shard:\n{log}");
    }

    // The same job on this machine alone, into another folder.
    let o = Command::new(env!("CARGO_BIN_EXE_bumpmap"))
        .args(["job", "job.toml", "-o", "single/", "-q"])
        .current_dir(&work)
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o.stderr));
    let (sharded, single) = (tree(&work.join("frames")), tree(&work.join("single")));
    assert_eq!(sharded.len(), 2 * 9 + 1, "18 frames and the manifest: {:?}", sharded.keys());
    assert!(sharded == single, "the array's frames differ from a single-machine run");
    drop(daemons);
    eprintln!("Slurm: the 4-task array ran in {array_time:.1?}, the whole test in {:.1?}", started.elapsed());
}
