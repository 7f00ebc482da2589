//! A real single-node Slurm cluster (munged + slurmctld + slurmd) for the
//! integration tests, without systemd and without touching the machine's
//! own Slurm or MUNGE setup.
//!
//! Everything lives in a private directory under `std::env::temp_dir()`:
//! a fresh MUNGE key and socket, `slurm.conf`, state and spool directories,
//! pid and log files. The controller and the node are both called
//! [`NODE`] (`localhost`, which slurmctld accepts as "this host") and are
//! reached at 127.0.0.1 on two free TCP ports, so nothing depends on the
//! hostname resolving. The daemons run in the foreground as child
//! processes; [`Cluster::stop`] (also run by `Drop`) cancels what is left
//! in the queue, stops them by PID (SIGTERM, then SIGKILL after a
//! timeout) and removes the directory. A small watchdog process SIGKILLs
//! the daemons if the test process dies without running `Drop`.
//!
//! Needs the Debian packages `slurmctld slurmd slurm-client munge`
//! (Slurm 22.05). Runs as root or as any user: SlurmUser and SlurmdUser
//! are whoever runs the test, and so are the jobs.
//! Set `ISDLAB_SLURM_KEEP=1` to keep the directory for inspection.

use std::fs;
use std::io;
use std::net::TcpListener;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::thread::sleep;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// Name of the controller host and of the only node.
pub const NODE: &str = "localhost";
/// Partition of the node (the default one).
pub const PARTITION: &str = "debug";
/// The fewest CPUs [`Cluster::start`] gives the node, whatever the
/// machine has, so that a 4-task array runs in one round (the tasks then
/// share the real cores).
pub const MIN_CPUS: u32 = 4;
/// How long [`Cluster::start`] waits for the node to become idle.
pub const START_TIMEOUT: Duration = Duration::from_secs(30);
/// How long [`Cluster::sbatch_wait`] waits for the jobs to finish.
pub const SBATCH_TIMEOUT: Duration = Duration::from_secs(120);
/// How long a daemon gets to exit after SIGTERM before SIGKILL.
pub const STOP_TIMEOUT: Duration = Duration::from_secs(5);

/// The programs the cluster needs.
const PROGRAMS: [&str; 7] = [
    "slurmctld",
    "slurmd",
    "munged",
    "sbatch",
    "sinfo",
    "squeue",
    "scancel",
];

/// Why a cluster cannot be started here (a program missing), or None
/// when it can. The message names what to install.
pub fn missing_prerequisite() -> Option<String> {
    let missing: Vec<&str> = PROGRAMS
        .iter()
        .copied()
        .filter(|p| find_program(p).is_none())
        .collect();
    if missing.is_empty() {
        None
    } else {
        Some(format!(
            "{} not installed (apt-get install slurmctld slurmd slurm-client munge)",
            missing.join(", ")
        ))
    }
}

/// A running single-node cluster; stopped on drop.
pub struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
    cpus: u32,
    real_memory_mb: u64,
    /// SlurmUser and SlurmdUser: whoever runs the test (root or not).
    user: String,
    ctld_port: u16,
    slurmd_port: u16,
    /// Time from the start of [`Cluster::start`] to the node being idle.
    pub start_to_idle: Duration,
    /// munged, slurmctld, slurmd, in start order (stopped: slurmd and
    /// slurmctld together, then munged).
    daemons: Vec<Daemon>,
    watchdog: Option<(Child, ChildStdin)>,
    submissions: std::cell::Cell<u32>,
    stopped: bool,
}

struct Daemon {
    name: &'static str,
    child: Child,
    /// Its stdout and stderr (Slurm daemons with -D log there too).
    out: PathBuf,
}

impl Cluster {
    /// Starts munged, slurmctld and slurmd in a fresh private directory
    /// and waits until the node is idle (at most [`START_TIMEOUT`]). The
    /// node has the machine's CPUs, at least [`MIN_CPUS`]. On failure
    /// everything started is stopped again and the error carries the
    /// daemons' log tails.
    pub fn start() -> Result<Cluster, String> {
        let (real_cpus, _) = hardware()?;
        Self::start_with(real_cpus.max(MIN_CPUS), START_TIMEOUT)
    }

    /// [`Cluster::start`] with a node of exactly `cpus` CPUs (more or
    /// fewer than the machine has: `SlurmdParameters=config_overrides`)
    /// and a timeout for the node to become idle.
    pub fn start_with(cpus: u32, timeout: Duration) -> Result<Cluster, String> {
        if let Some(why) = missing_prerequisite() {
            return Err(why);
        }
        let t0 = Instant::now();
        let (_, real_memory_mb) = hardware()?;
        let user = current_user()?;
        let dir = private_dir()?;
        let (ctld_port, slurmd_port) = free_ports().map_err(|e| format!("free ports: {e}"))?;
        let mut cluster = Cluster {
            conf: dir.join("slurm.conf"),
            dir,
            cpus: cpus.max(1),
            real_memory_mb,
            user,
            ctld_port,
            slurmd_port,
            start_to_idle: Duration::ZERO,
            daemons: Vec::new(),
            watchdog: None,
            submissions: std::cell::Cell::new(0),
            stopped: false,
        };
        // On error `cluster` is dropped here, which stops what was started.
        cluster.boot(t0, timeout)?;
        Ok(cluster)
    }

    fn boot(&mut self, t0: Instant, timeout: Duration) -> Result<(), String> {
        let d = self.dir.clone();
        for sub in ["state", "spool", "log", "run"] {
            mkdir(&d.join(sub), 0o700)?;
        }
        // munged refuses a socket in a 0700 directory (clients must reach
        // it): 0711.
        mkdir(&d.join("munge"), 0o711)?;
        let key = d.join("munge.key");
        let mut bytes = vec![0u8; 1024];
        io::Read::read_exact(&mut fs::File::open("/dev/urandom").map_err(s)?, &mut bytes)
            .map_err(s)?;
        fs::write(&key, &bytes).map_err(s)?;
        fs::set_permissions(&key, fs::Permissions::from_mode(0o400)).map_err(s)?;
        fs::write(&self.conf, self.slurm_conf()).map_err(s)?;

        let socket = self.munge_socket();
        self.spawn(
            "munged",
            &[
                "-F".into(),
                "--force".into(),
                format!("--key-file={}", key.display()),
                format!("--socket={}", socket.display()),
                format!("--pid-file={}", d.join("run/munged.pid").display()),
                format!("--log-file={}", d.join("log/munged.log").display()),
                format!("--seed-file={}", d.join("run/munged.seed").display()),
            ],
        )?;
        self.wait_for(Duration::from_secs(10), "the munged socket", |_| {
            Ok(socket.exists())
        })?;
        let conf = self.conf.display().to_string();
        self.spawn("slurmctld", &["-D".into(), "-f".into(), conf.clone()])?;
        self.spawn(
            "slurmd",
            &["-D".into(), "-N".into(), NODE.into(), "-f".into(), conf],
        )?;
        self.arm_watchdog()?;

        let remaining = timeout.saturating_sub(t0.elapsed());
        self.wait_for(remaining, "the node to become idle", |c| {
            let out = c.command("sinfo").args(["-h", "-o", "%T"]).output();
            Ok(matches!(out, Ok(o) if o.status.success()
                && String::from_utf8_lossy(&o.stdout).trim() == "idle"))
        })?;
        self.start_to_idle = t0.elapsed();
        Ok(())
    }

    /// The private directory (conf, logs, state).
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The private slurm.conf (what SLURM_CONF points at).
    pub fn conf(&self) -> &Path {
        &self.conf
    }

    /// Number of CPUs of the node (as configured; see [`Cluster::start`]).
    pub fn cpus(&self) -> u32 {
        self.cpus
    }

    /// A Slurm client command (`sinfo`, `squeue`, `scontrol`, ...) talking
    /// to this cluster: SLURM_CONF set, every other SLURM_* variable of the
    /// caller's environment removed.
    pub fn command(&self, program: &str) -> Command {
        let mut cmd = Command::new(find_program(program).unwrap_or_else(|| program.into()));
        for (k, _) in std::env::vars_os() {
            if k.to_string_lossy().starts_with("SLURM_") {
                cmd.env_remove(&k);
            }
        }
        cmd.env("SLURM_CONF", &self.conf).stdin(Stdio::null());
        cmd
    }

    /// `sbatch --wait` of a batch script (options such as `--array` can be
    /// `#SBATCH` lines in it) with `workdir` as the jobs' working
    /// directory (their `slurm-*.out` files land there). Returns sbatch's
    /// stdout ("Submitted batch job N") once every job has ended, or an
    /// error (with the jobs' outputs and the daemons' log tails) if sbatch
    /// failed, a job failed, or [`SBATCH_TIMEOUT`] passed (the jobs are
    /// then cancelled). sbatch polls every 2 s, so this takes 2 s at
    /// least; the first job after `start` can wait up to ~3 s more for the
    /// controller's first scheduling pass.
    pub fn sbatch_wait(&self, script: &Path, workdir: &Path) -> Result<String, String> {
        self.sbatch_wait_with(script, workdir, &[], SBATCH_TIMEOUT)
    }

    /// [`Cluster::sbatch_wait`] with extra sbatch options (before the
    /// script, so they override its `#SBATCH` lines) and a timeout.
    pub fn sbatch_wait_with(
        &self,
        script: &Path,
        workdir: &Path,
        args: &[&str],
        timeout: Duration,
    ) -> Result<String, String> {
        let n = self.submissions.get() + 1;
        self.submissions.set(n);
        let out_path = self.dir.join(format!("log/sbatch-{n}.out"));
        let err_path = self.dir.join(format!("log/sbatch-{n}.err"));
        let mut child = self
            .command("sbatch")
            .arg("--wait")
            .arg(format!("--chdir={}", workdir.display()))
            .args(args)
            .arg(script)
            .stdout(fs::File::create(&out_path).map_err(s)?)
            .stderr(fs::File::create(&err_path).map_err(s)?)
            .spawn()
            .map_err(|e| format!("spawn sbatch: {e}"))?;
        let t0 = Instant::now();
        let status = loop {
            match child.try_wait().map_err(s)? {
                Some(st) => break Some(st),
                None if t0.elapsed() > timeout => break None,
                None => sleep(Duration::from_millis(20)),
            }
        };
        let stdout = fs::read_to_string(&out_path).unwrap_or_default();
        let stderr = fs::read_to_string(&err_path).unwrap_or_default();
        match status {
            Some(st) if st.success() => Ok(stdout),
            other => {
                let what = match other {
                    Some(st) => format!("sbatch --wait failed ({st})"),
                    None => {
                        let _ = child.kill();
                        let _ = child.wait();
                        self.cancel_all();
                        format!("sbatch --wait still running after {timeout:?}")
                    }
                };
                Err(format!(
                    "{what} for {}\nstdout: {stdout}\nstderr: {stderr}\n{}{}",
                    script.display(),
                    job_outputs(workdir),
                    self.log_tails()
                ))
            }
        }
    }

    /// The last lines of each daemon's output, for error messages.
    pub fn log_tails(&self) -> String {
        let mut msg = String::new();
        for d in &self.daemons {
            msg += &format!("--- {} ({}):\n", d.name, d.out.display());
            msg += &tail(&d.out, 25);
        }
        msg
    }

    /// Cancels the jobs left in the queue, stops slurmd, slurmctld and
    /// munged (SIGTERM, SIGKILL after [`STOP_TIMEOUT`]) and removes the
    /// directory. Idempotent; also run by `Drop`. Errs if a daemon had to
    /// be killed or had died before.
    pub fn stop(&mut self) -> Result<(), String> {
        if self.stopped {
            return Ok(());
        }
        self.stopped = true;
        let mut problems = Vec::new();
        if self.daemons.len() == 3 {
            self.cancel_all();
        }
        // A cancelled job's slurmstepd takes a moment to exit.
        let t0 = Instant::now();
        while !self.stepds().is_empty() && t0.elapsed() < STOP_TIMEOUT {
            sleep(Duration::from_millis(20));
        }
        // Disarm the watchdog first, while the daemons are still our
        // unreaped children (so their PIDs cannot have been reused).
        if let Some((mut w, stdin)) = self.watchdog.take() {
            let _ = w.kill();
            let _ = w.wait();
            drop(stdin);
        }
        // slurmd and slurmctld together, then munged (they use it to the
        // end).
        let mut daemons = std::mem::take(&mut self.daemons);
        let munged: Vec<Daemon> = match daemons.first() {
            Some(d) if d.name == "munged" => vec![daemons.remove(0)],
            _ => Vec::new(),
        };
        for group in [daemons, munged] {
            let mut group = group;
            for d in group.iter_mut() {
                if let Err(e) = terminate(d) {
                    problems.push(e);
                }
            }
            for d in group.iter_mut() {
                if let Err(e) = reap(d) {
                    problems.push(e);
                }
            }
            if !problems.is_empty() {
                for d in &group {
                    problems.push(format!("--- {}:\n{}", d.name, tail(&d.out, 25)));
                }
            }
        }
        let left = self.stepds();
        if !left.is_empty() {
            problems.push(format!("slurmstepd {left:?} still running: killed"));
            for pid in left {
                let _ = Command::new("kill")
                    .args(["-KILL", &pid.to_string()])
                    .stderr(Stdio::null())
                    .status();
            }
        }
        if std::env::var_os("ISDLAB_SLURM_KEEP").is_none() {
            let _ = fs::remove_dir_all(&self.dir);
        } else {
            eprintln!("slurm test cluster kept in {}", self.dir.display());
        }
        if problems.is_empty() {
            Ok(())
        } else {
            Err(problems.join("\n"))
        }
    }

    /// PIDs of this cluster's slurmstepd processes (the job steps slurmd
    /// forks; their environment carries this cluster's SLURM_CONF).
    pub fn stepds(&self) -> Vec<u32> {
        let needle = format!("SLURM_CONF={}", self.conf.display());
        let Ok(rd) = fs::read_dir("/proc") else {
            return Vec::new();
        };
        rd.filter_map(|e| e.ok()?.file_name().to_str()?.parse::<u32>().ok())
            .filter(|pid| {
                let comm = fs::read_to_string(format!("/proc/{pid}/comm")).unwrap_or_default();
                comm.trim() == "slurmstepd"
                    && fs::read(format!("/proc/{pid}/environ"))
                        .map(|env| env.split(|&b| b == 0).any(|kv| kv == needle.as_bytes()))
                        .unwrap_or(false)
            })
            .collect()
    }

    // ----- internals -----

    fn munge_socket(&self) -> PathBuf {
        self.dir.join("munge/munge.socket")
    }

    fn slurm_conf(&self) -> String {
        let d = self.dir.display();
        format!(
            "# Private single-node test cluster (tests/common/slurm.rs).\n\
             ClusterName=isdlabtest\n\
             SlurmctldHost={NODE}(127.0.0.1)\n\
             SlurmctldPort={ctld}\n\
             SlurmdPort={slurmd}\n\
             AuthType=auth/munge\n\
             CredType=cred/munge\n\
             AuthInfo=socket={socket}\n\
             SlurmUser={user}\n\
             SlurmdUser={user}\n\
             StateSaveLocation={d}/state\n\
             SlurmdSpoolDir={d}/spool\n\
             SlurmctldPidFile={d}/run/slurmctld.pid\n\
             SlurmdPidFile={d}/run/slurmd.pid\n\
             SlurmctldLogFile={d}/log/slurmctld.log\n\
             SlurmdLogFile={d}/log/slurmd.log\n\
             ProctrackType=proctrack/linuxproc\n\
             TaskPlugin=task/none\n\
             MpiDefault=none\n\
             SwitchType=switch/none\n\
             ReturnToService=2\n\
             MinJobAge=4\n\
             SchedulerType=sched/backfill\n\
             SelectType=select/cons_tres\n\
             SelectTypeParameters=CR_Core\n\
             SlurmdParameters=config_overrides\n\
             SchedulerParameters=batch_sched_delay=0\n\
             JobCompType=jobcomp/none\n\
             AccountingStorageType=accounting_storage/none\n\
             MailProg=/bin/true\n\
             NodeName={NODE} NodeAddr=127.0.0.1 CPUs={cpus} RealMemory={mem} State=UNKNOWN\n\
             PartitionName={PARTITION} Nodes={NODE} Default=YES MaxTime=INFINITE State=UP\n",
            ctld = self.ctld_port,
            slurmd = self.slurmd_port,
            socket = self.munge_socket().display(),
            cpus = self.cpus,
            mem = self.real_memory_mb,
            user = self.user,
        )
    }

    fn spawn(&mut self, name: &'static str, args: &[String]) -> Result<(), String> {
        let out = self.dir.join(format!("log/{name}.out"));
        let file = fs::File::create(&out).map_err(s)?;
        let child = self
            .command(name)
            .args(args)
            .stdout(file.try_clone().map_err(s)?)
            .stderr(file)
            .spawn()
            .map_err(|e| format!("spawn {name}: {e}"))?;
        self.daemons.push(Daemon { name, child, out });
        Ok(())
    }

    /// A `sh` that SIGKILLs the daemons when its stdin closes, i.e. when
    /// this process dies without stopping them; disarmed by `stop`.
    fn arm_watchdog(&mut self) -> Result<(), String> {
        let pids: Vec<String> = self
            .daemons
            .iter()
            .map(|d| d.child.id().to_string())
            .collect();
        let mut w = Command::new("sh")
            .arg("-c")
            .arg("read _ignored; kill -KILL \"$@\" 2>/dev/null")
            .arg("slurm-watchdog")
            .args(&pids)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .map_err(|e| format!("spawn watchdog: {e}"))?;
        let stdin = w.stdin.take().ok_or("watchdog stdin")?;
        self.watchdog = Some((w, stdin));
        Ok(())
    }

    /// Polls `ready` until true; fails early (with the log tails) if a
    /// daemon exits, or after `timeout`.
    fn wait_for(
        &mut self,
        timeout: Duration,
        what: &str,
        ready: impl Fn(&Cluster) -> Result<bool, String>,
    ) -> Result<(), String> {
        let t0 = Instant::now();
        loop {
            if ready(self)? {
                return Ok(());
            }
            for d in self.daemons.iter_mut() {
                if let Some(st) = d.child.try_wait().map_err(s)? {
                    let name = d.name;
                    return Err(format!(
                        "{name} exited ({st}) while waiting for {what}\n{}",
                        self.log_tails()
                    ));
                }
            }
            if t0.elapsed() > timeout {
                let sinfo = self
                    .command("sinfo")
                    .arg("-N")
                    .arg("-l")
                    .output()
                    .map(|o| {
                        String::from_utf8_lossy(&o.stdout).to_string()
                            + &String::from_utf8_lossy(&o.stderr)
                    })
                    .unwrap_or_default();
                return Err(format!(
                    "timed out after {timeout:?} waiting for {what}\nsinfo: {sinfo}\n{}",
                    self.log_tails()
                ));
            }
            sleep(Duration::from_millis(50));
        }
    }

    /// Cancels every job of this cluster and waits (a few seconds at most)
    /// until the queue is empty, so no slurmstepd outlives the cluster.
    fn cancel_all(&self) {
        let ids = |c: &Cluster| -> Vec<String> {
            c.command("squeue")
                .args(["-h", "-o", "%i"])
                .output()
                .map(|o| {
                    String::from_utf8_lossy(&o.stdout)
                        .split_whitespace()
                        .map(String::from)
                        .collect()
                })
                .unwrap_or_default()
        };
        let jobs = ids(self);
        if jobs.is_empty() {
            return;
        }
        let _ = self.command("scancel").args(&jobs).output();
        let t0 = Instant::now();
        while !ids(self).is_empty() && t0.elapsed() < STOP_TIMEOUT {
            sleep(Duration::from_millis(100));
        }
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        if let Err(e) = self.stop() {
            eprintln!("slurm test cluster: {e}");
        }
    }
}

/// Sends SIGTERM unless the daemon has already exited.
fn terminate(d: &mut Daemon) -> Result<(), String> {
    if let Ok(Some(st)) = d.child.try_wait() {
        return Err(format!("{} had already exited ({st})", d.name));
    }
    let _ = Command::new("kill")
        .args(["-TERM", &d.child.id().to_string()])
        .stderr(Stdio::null())
        .status();
    Ok(())
}

/// Waits up to STOP_TIMEOUT for the daemon to exit, then SIGKILLs it.
fn reap(d: &mut Daemon) -> Result<(), String> {
    let t0 = Instant::now();
    loop {
        match d.child.try_wait() {
            Ok(Some(_)) | Err(_) => return Ok(()),
            Ok(None) if t0.elapsed() > STOP_TIMEOUT => {
                let _ = d.child.kill();
                let _ = d.child.wait();
                return Err(format!(
                    "{} ignored SIGTERM for {STOP_TIMEOUT:?}: killed",
                    d.name
                ));
            }
            Ok(None) => sleep(Duration::from_millis(10)),
        }
    }
}

fn s(e: impl std::fmt::Display) -> String {
    e.to_string()
}

fn mkdir(p: &Path, mode: u32) -> Result<(), String> {
    fs::create_dir(p).map_err(|e| format!("mkdir {}: {e}", p.display()))?;
    fs::set_permissions(p, fs::Permissions::from_mode(mode)).map_err(s)
}

/// A fresh 0711 directory under the temp dir (or /tmp when that path
/// would make the munge socket path too long for a Unix socket).
fn private_dir() -> Result<PathBuf, String> {
    let mut base = std::env::temp_dir();
    if base.as_os_str().len() > 60 {
        base = PathBuf::from("/tmp");
    }
    let nanos = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    for attempt in 0..100u32 {
        let dir = base.join(format!(
            "isdlab-slurm-{}-{nanos:x}-{attempt}",
            std::process::id()
        ));
        match fs::create_dir(&dir) {
            Ok(()) => {
                fs::set_permissions(&dir, fs::Permissions::from_mode(0o711)).map_err(s)?;
                return Ok(dir);
            }
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(format!("mkdir {}: {e}", dir.display())),
        }
    }
    Err("no fresh temp dir".into())
}

/// Two distinct free TCP ports on 127.0.0.1.
fn free_ports() -> io::Result<(u16, u16)> {
    let a = TcpListener::bind("127.0.0.1:0")?;
    let b = TcpListener::bind("127.0.0.1:0")?;
    Ok((a.local_addr()?.port(), b.local_addr()?.port()))
}

/// The machine's CPUs and memory (MB) as `slurmd -C` reports them.
fn hardware() -> Result<(u32, u64), String> {
    let out = Command::new(find_program("slurmd").ok_or("slurmd not installed")?)
        .arg("-C")
        .output()
        .map_err(|e| format!("slurmd -C: {e}"))?;
    let text = String::from_utf8_lossy(&out.stdout);
    let field = |name: &str| {
        text.split_whitespace()
            .find_map(|kv| kv.strip_prefix(name))
            .and_then(|v| v.parse::<u64>().ok())
    };
    match (field("CPUs="), field("RealMemory=")) {
        (Some(cpus), Some(mem)) => Ok((cpus as u32, mem)),
        _ => Err(format!("slurmd -C printed no CPUs/RealMemory: {text}")),
    }
}

/// A program on PATH or in the sbin directories (not on a user's PATH).
fn find_program(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .chain(["/usr/sbin", "/sbin", "/usr/local/sbin", "/usr/bin"].map(PathBuf::from))
        .map(|d| d.join(name))
        .find(|p| {
            fs::metadata(p)
                .map(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
                .unwrap_or(false)
        })
}

/// The name of the user running the tests (`id -un`).
fn current_user() -> Result<String, String> {
    let out = Command::new("id")
        .arg("-un")
        .output()
        .map_err(|e| format!("id -un: {e}"))?;
    let name = String::from_utf8_lossy(&out.stdout).trim().to_string();
    if out.status.success() && !name.is_empty() {
        Ok(name)
    } else {
        Err(format!(
            "id -un found no user name: {}",
            String::from_utf8_lossy(&out.stderr)
        ))
    }
}

fn tail(path: &Path, lines: usize) -> String {
    let text = fs::read_to_string(path).unwrap_or_else(|e| format!("(unreadable: {e})\n"));
    let all: Vec<&str> = text.lines().collect();
    let mut out = all[all.len().saturating_sub(lines)..].join("\n");
    out.push('\n');
    out
}

/// The tails of the jobs' slurm-*.out files in `workdir`.
fn job_outputs(workdir: &Path) -> String {
    let mut files: Vec<PathBuf> = fs::read_dir(workdir)
        .map(|rd| {
            rd.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.file_name()
                        .map(|n| n.to_string_lossy().starts_with("slurm-"))
                        .unwrap_or(false)
                })
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    let mut msg = String::new();
    for f in files {
        msg += &format!("--- job output {}:\n{}", f.display(), tail(&f, 15));
    }
    msg
}
