//! The scheduler drivers in `examples/`, run for real: a one-node Slurm cluster
//! (`examples/slurm/local-cluster.sh`, Debian's slurm-wlm and munge) runs the job array and its
//! dependent merge from `examples/slurm/submit.sh`, and a local Ray cluster runs
//! `examples/ray/ray_eval.py`. In both, one shard's harness is killed (SIGKILL, as a lost node or
//! the OOM killer ends it) partway; the retry finishes it with `--resume`, and the merged run equals
//! an unsharded run in every non-timing column: nothing lost, nothing run twice.
//!
//! Slurm needs its daemons and root (skipped otherwise, and failing under CI, which installs them);
//! Ray needs the `ray` package in `HARNESS_PYTHON`'s environment.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use e2e::{harness_bin, run_ok};
use results::EpisodeRecord;

/// The run every test shards: 40 short expert episodes on two tasks, no cameras, so that a shard
/// of 13 or 14 takes a couple of seconds and can be killed partway.
const OPTIONS: [&str; 10] = [
    "--task",
    "close_box",
    "--task",
    "toilet_seat_down",
    "--trials",
    "20",
    "--cameras",
    "none",
    "--seed",
    "11",
];
const SHARDS: usize = 3;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

fn records(dir: &Path) -> Vec<EpisodeRecord> {
    let (mut records, _) =
        results::episodes_csv::read(&dir.join("episodes.csv")).expect("episodes.csv reads");
    records.sort_by_key(|r| r.key());
    records
}

fn without_timing(records: &[EpisodeRecord]) -> Vec<EpisodeRecord> {
    records.iter().map(EpisodeRecord::without_timing).collect()
}

/// The unsharded run's records, which every scheduler's merged run must equal.
fn reference(dir: &Path) -> Vec<EpisodeRecord> {
    let mut args = OPTIONS.to_vec();
    args.extend(["--workers", "2", "--out", dir.to_str().unwrap()]);
    run_ok(&args);
    let records = records(dir);
    assert_eq!(records.len(), 40);
    records
}

/// Checks the merged folder against the reference, and that no shard holds an episode twice.
fn check_merged(run_dir: &Path, want: &[EpisodeRecord]) {
    let merged = records(&run_dir.join("merged"));
    assert_eq!(without_timing(&merged), without_timing(want));
    for i in 0..SHARDS {
        let shard = records(&run_dir.join(format!("shard-{i}")));
        let keys: HashSet<_> = shard.iter().map(|r| r.key()).collect();
        assert_eq!(keys.len(), shard.len(), "shard {i} holds an episode twice");
    }
}

fn data_rows(csv: &Path) -> usize {
    std::fs::read_to_string(csv)
        .map(|s| s.matches('\n').count().saturating_sub(1))
        .unwrap_or(0)
}

/// Waits until shard `index` has written an episode, then kills its harness with SIGKILL;
/// returns the rows it had written. The process is found by its `--out` folder.
fn kill_shard_partway(run_dir: &Path, index: usize, deadline: Duration) -> usize {
    let out = run_dir.join(format!("shard-{index}"));
    let pattern = format!("--out {}", out.display());
    let began = Instant::now();
    loop {
        let rows = data_rows(&out.join("episodes.csv"));
        if rows >= 1 {
            let killed = Command::new("pkill")
                .args(["-KILL", "-f", "--", &pattern])
                .status()
                .expect("run pkill");
            assert!(
                killed.success(),
                "shard {index}'s harness had finished ({rows} rows) before it could be killed"
            );
            return rows;
        }
        assert!(
            began.elapsed() < deadline,
            "shard {index} wrote no episode within {deadline:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A line on the terminal past the test harness's output capture, so that CI's log shows the
/// schedulers' times and the skips.
fn say(line: String) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "{line}");
}

fn output_text(output: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    )
}

// ---------------------------------------------------------------------------------------------
// Slurm

/// The one-node cluster of `examples/slurm/local-cluster.sh`, stopped (by the PIDs it started)
/// when dropped.
struct SlurmCluster {
    dir: PathBuf,
}

impl SlurmCluster {
    fn script() -> PathBuf {
        repo().join("examples/slurm/local-cluster.sh")
    }

    fn start(dir: PathBuf) -> SlurmCluster {
        let output = Command::new("bash")
            .arg(Self::script())
            .args(["start", dir.to_str().unwrap()])
            .output()
            .expect("run local-cluster.sh");
        let cluster = SlurmCluster { dir };
        assert!(
            output.status.success(),
            "the Slurm cluster did not start: {}",
            output_text(&output)
        );
        cluster
    }

    fn conf(&self) -> PathBuf {
        self.dir.join("slurm.conf")
    }

    fn command(&self, program: &str) -> Command {
        let mut command = Command::new(program);
        command.env("SLURM_CONF", self.conf());
        command
    }

    /// Job ID and state of every job in the queue, with the reason it waits.
    fn queue(&self) -> Vec<(String, String, String)> {
        let output = self
            .command("squeue")
            .args(["-h", "-o", "%i %T %r"])
            .output()
            .expect("run squeue");
        String::from_utf8_lossy(&output.stdout)
            .lines()
            .filter_map(|line| {
                let mut parts = line.split_whitespace().map(str::to_string);
                Some((
                    parts.next()?,
                    parts.next()?,
                    parts.next().unwrap_or_default(),
                ))
            })
            .collect()
    }

    fn wait_until(
        &self,
        what: &str,
        deadline: Duration,
        done: impl Fn(&[(String, String, String)]) -> bool,
    ) {
        let began = Instant::now();
        loop {
            let queue = self.queue();
            if done(&queue) {
                return;
            }
            assert!(
                began.elapsed() < deadline,
                "Slurm: {what} did not happen within {deadline:?}; the queue: {queue:?}; logs in {}",
                self.dir.join("log").display()
            );
            std::thread::sleep(Duration::from_millis(200));
        }
    }
}

impl Drop for SlurmCluster {
    fn drop(&mut self) {
        let _ = Command::new("bash")
            .arg(Self::script())
            .args(["stop", self.dir.to_str().unwrap()])
            .status();
    }
}

/// Whether this machine can run the Slurm test: the daemons are installed and we are root. Under
/// CI (`CI` set) a missing piece fails the test instead of skipping it.
fn slurm_available() -> bool {
    let installed = [
        "/usr/sbin/slurmctld",
        "/usr/sbin/slurmd",
        "/usr/sbin/munged",
    ]
    .iter()
    .all(|p| Path::new(p).exists());
    let root = Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0");
    if installed && root {
        return true;
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "the Slurm test needs slurm-wlm and munge (.ci/run installs them) and root"
    );
    say("SKIPPED the Slurm test: it needs slurm-wlm, munge and root".to_string());
    false
}

/// Submits `examples/slurm/submit.sh` and returns (array job, merge job).
fn submit(cluster: &SlurmCluster, run_dir: &Path) -> (String, String) {
    let output = cluster
        .command("bash")
        .arg(repo().join("examples/slurm/submit.sh"))
        .args(OPTIONS)
        .env("RUN_DIR", run_dir)
        .env("SHARDS", SHARDS.to_string())
        .env("CPUS_PER_SHARD", "1")
        .env("HARNESS", harness_bin())
        .output()
        .expect("run submit.sh");
    let text = output_text(&output);
    assert!(output.status.success(), "submit.sh failed: {text}");
    // "array job 12 (3 shards), merge job 13"
    let words: Vec<&str> = text.split_whitespace().collect();
    let after = |word: &str| {
        let i = words.iter().position(|w| *w == word).expect(&text);
        words[i + 2].trim_end_matches(',').to_string()
    };
    (after("array"), after("merge"))
}

#[test]
fn a_slurm_job_array_and_its_merge_equal_an_unsharded_run_after_a_shard_is_killed() {
    if !slurm_available() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let want = reference(&tmp.path().join("reference"));
    let cluster = SlurmCluster::start(tmp.path().join("slurm"));
    let run_dir = tmp.path().join("run");
    let began = Instant::now();

    // The array of three shards and its merge; shard 1 is killed partway, so the array fails
    // and the merge's afterok dependency can never be met.
    let (array, merge) = submit(&cluster, &run_dir);
    let rows = kill_shard_partway(&run_dir, 1, Duration::from_secs(120));
    cluster.wait_until(
        "the array ends with the merge left waiting",
        Duration::from_secs(120),
        |queue| {
            queue.len() == 1
                && queue[0].0 == merge
                && queue[0].2.contains("DependencyNeverSatisfied")
        },
    );
    assert!(!run_dir.join("merged").exists());
    let status = cluster.command("scancel").arg(&merge).status().unwrap();
    assert!(status.success());

    // Submitting the same run again: shards 0 and 2 find nothing left to do, shard 1 resumes.
    let (again, merge_again) = submit(&cluster, &run_dir);
    cluster.wait_until(
        "the second array and merge finish",
        Duration::from_secs(180),
        |q| q.is_empty(),
    );
    check_merged(&run_dir, &want);
    let log = std::fs::read_to_string(run_dir.join(format!("harness-eval-{again}_1.out")))
        .expect("shard 1's second log");
    assert!(log.contains("resuming"), "{log}");
    say(format!(
        "Slurm: array {array} (shard 1 killed after {rows} episodes), merge {merge} cancelled, \
         array {again} and merge {merge_again}: {:.1} s",
        began.elapsed().as_secs_f64()
    ));
}

// ---------------------------------------------------------------------------------------------
// Ray

#[test]
fn the_ray_driver_retries_a_killed_shard_and_merges_to_an_unsharded_run() {
    let Some(python) = e2e::required_env("HARNESS_PYTHON", "the Ray driver test") else {
        return;
    };
    let has_ray = Command::new(&python)
        .args(["-c", "import ray"])
        .status()
        .is_ok_and(|s| s.success());
    if !has_ray {
        assert!(
            std::env::var_os("CI").is_none(),
            "{python} has no `ray` package under CI (.ci/run installs it)"
        );
        say(format!(
            "SKIPPED the Ray driver test: {python} has no `ray` package"
        ));
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let want = reference(&tmp.path().join("reference"));
    let run_dir = tmp.path().join("run");
    let began = Instant::now();
    // The driver starts a local Ray cluster (no RAY_ADDRESS) and shuts it down when it ends.
    let mut driver = Command::new(&python)
        .arg(repo().join("examples/ray/ray_eval.py"))
        .args(["--shards", &SHARDS.to_string(), "--cpus-per-shard", "1"])
        .arg("--run-dir")
        .arg(&run_dir)
        .arg("--harness")
        .arg(harness_bin())
        .arg("--")
        .args(OPTIONS)
        .env_remove("RAY_ADDRESS")
        .env("RAY_TMPDIR", tmp.path())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start the Ray driver");
    let rows = kill_shard_partway(&run_dir, 1, Duration::from_secs(180));
    let output = {
        // The driver's own deadline: Ray's retry resumes the shard, then the merge.
        let deadline = Instant::now() + Duration::from_secs(300);
        while driver.try_wait().unwrap().is_none() {
            if Instant::now() > deadline {
                let _ = driver.kill();
                panic!("the Ray driver did not finish within 5 minutes");
            }
            std::thread::sleep(Duration::from_millis(200));
        }
        driver.wait_with_output().unwrap()
    };
    let text = output_text(&output);
    assert!(output.status.success(), "the Ray driver failed: {text}");
    assert!(
        text.contains("3/3 shards done, 40 episodes finished"),
        "{text}"
    );
    check_merged(&run_dir, &want);
    say(format!(
        "Ray: shard 1 killed after {rows} episodes, retried and merged in {:.1} s",
        began.elapsed().as_secs_f64()
    ));
}

// ---------------------------------------------------------------------------------------------
// Kubernetes (no cluster in CI: the manifests' own pod commands, run as processes)

/// The shell command of the first container of a manifest, read with PyYAML.
fn pod_command(python: &str, manifest: &Path) -> String {
    let script = "import sys, yaml\n\
                  job = yaml.safe_load(open(sys.argv[1]))\n\
                  spec = job['spec']\n\
                  container = spec['template']['spec']['containers'][0]\n\
                  assert container['command'] == ['/bin/sh', '-c'], container['command']\n\
                  print(spec.get('completionMode', ''), spec.get('completions', 1))\n\
                  print(container['args'][0], end='')\n";
    let output = Command::new(python)
        .args(["-c", script])
        .arg(manifest)
        .output()
        .expect("run python");
    assert!(output.status.success(), "{}", output_text(&output));
    String::from_utf8(output.stdout).unwrap()
}

/// Runs a pod's command as Kubernetes would (sh -c, JOB_COMPLETION_INDEX set), with `harness`
/// on the PATH and `/runs` moved into the test's folder.
fn pod(command: &str, runs: &Path, index: Option<usize>) -> std::process::Child {
    let bin_dir = harness_bin().parent().unwrap().to_path_buf();
    let path = format!(
        "{}:{}",
        bin_dir.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let mut pod = Command::new("/bin/sh");
    pod.args([
        "-c",
        &command.replace("/runs/", &format!("{}/", runs.display())),
    ])
    .env("PATH", path)
    .stdout(std::process::Stdio::null())
    .stderr(std::process::Stdio::piped());
    if let Some(i) = index {
        pod.env("JOB_COMPLETION_INDEX", i.to_string());
    }
    pod.spawn().expect("start the pod's command")
}

#[test]
fn the_kubernetes_indexed_job_commands_shard_resume_and_merge_to_an_unsharded_run() {
    let Some(python) = e2e::required_env("HARNESS_PYTHON", "the Kubernetes manifest test") else {
        return;
    };
    if !Command::new(&python)
        .args(["-c", "import yaml"])
        .status()
        .is_ok_and(|s| s.success())
    {
        assert!(
            std::env::var_os("CI").is_none(),
            "{python} has no PyYAML under CI"
        );
        say(format!(
            "SKIPPED the Kubernetes manifest test: {python} has no PyYAML"
        ));
        return;
    }
    let examples = repo().join("examples/kubernetes");
    let eval = pod_command(&python, &examples.join("eval-job.yaml"));
    let (header, eval) = eval.split_once('\n').unwrap();
    assert_eq!(header, "Indexed 10");
    // The manifest's experiment and its 10 completions, swapped for the test's run in 3.
    let experiment = "--task all --runs 3 --shard auto --shard-count 10";
    assert!(eval.contains(experiment), "{eval}");
    let eval = eval.replace(
        experiment,
        &format!("{} --shard auto --shard-count {SHARDS}", OPTIONS.join(" ")),
    );
    let merge = pod_command(&python, &examples.join("merge-job.yaml"));
    let merge = merge.split_once('\n').unwrap().1.to_string();

    let tmp = tempfile::tempdir().unwrap();
    let want = reference(&tmp.path().join("reference"));
    let runs = tmp.path().join("runs");
    let run_dir = runs.join("sweep");
    // Pods 0 and 2 run; pod 1 is killed partway and replaced by a pod with the same index.
    let mut pods: Vec<_> = (0..SHARDS).map(|i| pod(&eval, &runs, Some(i))).collect();
    let rows = kill_shard_partway(&run_dir, 1, Duration::from_secs(120));
    for (i, p) in pods.iter_mut().enumerate() {
        let status = p.wait().unwrap();
        assert_eq!(status.success(), i != 1, "pod {i}: {status}");
    }
    let replacement = pod(&eval, &runs, Some(1)).wait_with_output().unwrap();
    assert!(
        replacement.status.success(),
        "{}",
        output_text(&replacement)
    );
    assert!(
        String::from_utf8_lossy(&replacement.stderr).contains("already finished"),
        "the replacement pod did not resume: {}",
        output_text(&replacement)
    );
    let merged = pod(&merge, &runs, None).wait_with_output().unwrap();
    assert!(merged.status.success(), "{}", output_text(&merged));
    check_merged(&run_dir, &want);
    say(format!(
        "Kubernetes commands: pod 1 killed after {rows} episodes, replaced, merged"
    ));
}

#[test]
fn shard_auto_reads_each_schedulers_variables_through_the_binary() {
    let tmp = tempfile::tempdir().unwrap();
    let run = |vars: &[(&str, &str)], extra: &[&str], out: &str| {
        let mut command = Command::new(harness_bin());
        command
            .args(["--task", "close_box", "--trials", "5", "--cameras", "none"])
            .args(["--shard", "auto"])
            .args(extra)
            .arg("--out")
            .arg(tmp.path().join(out))
            .env_remove("RUST_LOG");
        for name in [
            "SLURM_ARRAY_TASK_ID",
            "SLURM_ARRAY_TASK_MIN",
            "SLURM_ARRAY_TASK_MAX",
            "SLURM_ARRAY_TASK_STEP",
            "SLURM_ARRAY_TASK_COUNT",
            "JOB_COMPLETION_INDEX",
            "RANK",
            "WORLD_SIZE",
        ] {
            command.env_remove(name);
        }
        command.envs(vars.iter().copied());
        command.output().unwrap()
    };
    let trials = |out: &str| -> Vec<usize> {
        records(&tmp.path().join(out))
            .iter()
            .map(|r| r.trial)
            .collect()
    };
    let slurm = [
        ("SLURM_ARRAY_TASK_ID", "3"),
        ("SLURM_ARRAY_TASK_MIN", "1"),
        ("SLURM_ARRAY_TASK_MAX", "3"),
        ("SLURM_ARRAY_TASK_COUNT", "3"),
    ];
    assert!(run(&slurm, &[], "slurm").status.success());
    assert_eq!(trials("slurm"), vec![2]);
    let k8s = [("JOB_COMPLETION_INDEX", "0")];
    assert!(run(&k8s, &["--shard-count", "2"], "k8s").status.success());
    assert_eq!(trials("k8s"), vec![0, 2, 4]);
    let ranks = [("RANK", "1"), ("WORLD_SIZE", "2")];
    assert!(run(&ranks, &[], "rank").status.success());
    assert_eq!(trials("rank"), vec![1, 3]);
    let run_json = std::fs::read_to_string(tmp.path().join("rank/run.json")).unwrap();
    assert!(
        run_json.contains("\"index\": 1") && run_json.contains("\"count\": 2"),
        "{run_json}"
    );

    for (vars, extra, want) in [
        (&[][..], &[][..], "none of SLURM_ARRAY_TASK_ID"),
        (&k8s[..], &[][..], "--shard-count N"),
        (&[("RANK", "1")][..], &[][..], "WORLD_SIZE is not"),
        (
            &ranks[..],
            &["--shard-count", "4"][..],
            "--shard-count 4 disagrees",
        ),
    ] {
        let output = run(vars, extra, "refused");
        assert_eq!(output.status.code(), Some(2), "{}", output_text(&output));
        assert!(
            output_text(&output).contains(want),
            "{}",
            output_text(&output)
        );
        assert!(!tmp.path().join("refused/run.json").exists());
    }
}
