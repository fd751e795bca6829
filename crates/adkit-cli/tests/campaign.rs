//! The scripts of `examples/campaign`, run here without a cluster: a fake
//! `sbatch` that runs a job array as one process per task (with
//! SLURM_ARRAY_TASK_ID and the other array variables set) and a dependent
//! job only after its dependency succeeded, a fake `srun`, the Kubernetes
//! indexed job's commands with JOB_COMPLETION_INDEX, and the local loop.
//! Each merged sweep must equal one run byte for byte; every argument must
//! reach every shard as given ("$@"), and ADKIT= must choose the binary.
#![cfg(unix)]

use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A tiny sweep: four designs, a quick covariance and keep-out scan.
const SPEC: &str = "[sweep]\n[sweep.keys]\n\"gyro.arw_deg_per_sqrt_s_3sigma\" = [2.9e-6, 5.9e-6]\n\"trackers.ST1.sun_keepout_deg\" = [25.0, 35.0]\n";
/// The spec file's name has a space: "$@" must keep it one argument.
const SPEC_NAME: &str = "tiny spec.toml";
const SETS: [&str; 4] = ["--set", "covariance.orbits=2", "--set", "keepout.step_s=20"];

fn campaign_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/campaign")
}

fn script(name: &str) -> PathBuf {
    campaign_dir().join(name)
}

fn write_exe(path: &Path, text: &str) {
    std::fs::write(path, text).unwrap();
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755)).unwrap();
}

fn text(o: &Output) -> String {
    format!(
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Every file of a folder (hidden ones too), name to bytes, sorted.
fn folder(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

/// A fake `sbatch`: `--array=A-B` runs the script once per task, each a
/// process of its own (in parallel) with the array variables set; a job
/// with `--dependency=afterok:ID` runs only when job ID succeeded (else it
/// is cancelled, as --kill-on-invalid-dep=yes does). Output goes to
/// slurm-ID.out or slurm-ID_K.out in the submit folder; an unknown option
/// fails. A hard-coded `#SBATCH --cpus-per-task` in the script is refused.
const FAKE_SBATCH: &str = r#"#!/usr/bin/env bash
set -euo pipefail
state=${FAKE_SLURM:?}
parsable= array= dep= cpus=
while (($#)); do
  case $1 in
    --parsable) parsable=1 ;;
    --array=*) array=${1#*=} ;;
    --dependency=*) dep=${1#*=} ;;
    --cpus-per-task=*) cpus=${1#*=} ;;
    --export=ALL | --export=ALL,*) ;;
    --kill-on-invalid-dep=yes) ;;
    *=* | -*) echo "fake sbatch: unsupported option $1" >&2; exit 1 ;;
    *) break ;;
  esac
  shift
done
script=${1:?fake sbatch: no script}
shift
if grep -q '^#SBATCH[[:space:]]*--cpus-per-task' "$script"; then
  echo "fake sbatch: $script hard-codes --cpus-per-task" >&2
  exit 1
fi
id=$(cat "$state/next_id" 2>/dev/null || echo 100)
echo $((id + 1)) >"$state/next_id"
printf '%s\n' "$script" "$@" >"$state/job-$id.args"
if [[ -n $dep ]]; then
  [[ $dep == afterok:* ]] || { echo "fake sbatch: unsupported dependency $dep" >&2; exit 1; }
  d=${dep#afterok:}
  [[ -f $state/$d.rc ]] || { echo "fake sbatch: no job $d" >&2; exit 1; }
  if [[ $(cat "$state/$d.rc") != 0 ]]; then
    echo cancelled >"$state/$id.rc"
    echo "$id"
    exit 0
  fi
fi
# Slurm runs a copy of the script, not the file in the repository.
cp "$script" "$state/job-$id.sh"
export SLURM_JOB_ID=$id
if [[ -n $cpus ]]; then export SLURM_CPUS_PER_TASK=$cpus; fi
rc=0
if [[ -n $array ]]; then
  [[ $array =~ ^([0-9]+)-([0-9]+)$ ]] || { echo "fake sbatch: unsupported --array=$array" >&2; exit 1; }
  lo=${BASH_REMATCH[1]} hi=${BASH_REMATCH[2]}
  pids=()
  for ((k = lo; k <= hi; k++)); do
    SLURM_ARRAY_JOB_ID=$id SLURM_ARRAY_TASK_ID=$k SLURM_ARRAY_TASK_COUNT=$((hi - lo + 1)) \
      SLURM_ARRAY_TASK_MIN=$lo SLURM_ARRAY_TASK_MAX=$hi \
      bash "$state/job-$id.sh" "$@" >"slurm-${id}_$k.out" 2>&1 &
    pids+=($!)
  done
  for p in "${pids[@]}"; do wait "$p" || rc=1; done
else
  bash "$state/job-$id.sh" "$@" >"slurm-$id.out" 2>&1 || rc=1
fi
echo $rc >"$state/$id.rc"
if [[ -n $parsable ]]; then echo "$id"; else echo "Submitted batch job $id"; fi
"#;

/// A fake `srun`: only inside a job, at most the task's CPUs; logs its
/// arguments, then runs the command.
const FAKE_SRUN: &str = r#"#!/usr/bin/env bash
set -euo pipefail
[[ -n ${SLURM_JOB_ID:-} ]] || { echo "fake srun: not inside a job" >&2; exit 1; }
printf '%s\n' "$@" >"$(mktemp "$FAKE_SLURM/srun.XXXXXX")"
while (($#)); do
  case $1 in
    --ntasks=1) ;;
    --cpus-per-task=*)
      if ((${1#*=} > ${SLURM_CPUS_PER_TASK:-1})); then
        echo "fake srun: $1: more CPUs than the task has" >&2
        exit 1
      fi
      ;;
    -*) echo "fake srun: unsupported option $1" >&2; exit 1 ;;
    *) break ;;
  esac
  shift
done
exec "$@"
"#;

/// A wrapper that logs how it was called (its tag, RAYON_NUM_THREADS and
/// each argument on a line) into $CALLS, then runs the real adkit.
fn wrapper(path: &Path, tag: &str) {
    write_exe(
        path,
        &format!(
            "#!/bin/sh\nlog=$(mktemp \"$CALLS/{tag}.XXXXXX\")\n{{ echo \"threads=${{RAYON_NUM_THREADS:-}}\"; for a in \"$@\"; do echo \"arg=$a\"; done; }} >\"$log\"\nexec '{}' \"$@\"\n",
            env!("CARGO_BIN_EXE_adkit")
        ),
    );
}

/// One logged call: its tag, thread count and arguments.
struct Call {
    tag: String,
    threads: String,
    args: Vec<String>,
}

fn calls(dir: &Path) -> Vec<Call> {
    let mut v: Vec<Call> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            let name = e.file_name().to_string_lossy().into_owned();
            let body = std::fs::read_to_string(e.path()).unwrap();
            let mut lines = body.lines();
            let threads = lines.next().unwrap().strip_prefix("threads=").unwrap();
            Call {
                tag: name.split('.').next().unwrap().to_string(),
                threads: threads.to_string(),
                args: lines
                    .map(|l| l.strip_prefix("arg=").unwrap().to_string())
                    .collect(),
            }
        })
        .collect();
    v.sort_by(|a, b| a.args.cmp(&b.args));
    v
}

/// The test bed: a folder to submit from with the spec, fake Slurm tools
/// and an `adkit` wrapper on PATH, another wrapper to choose with ADKIT=.
struct Bed {
    _tmp: tempfile::TempDir,
    root: PathBuf,
    bin: PathBuf,
    chosen: PathBuf,
    slurm: PathBuf,
    calls: PathBuf,
}

impl Bed {
    fn new() -> Bed {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().to_path_buf();
        let (bin, slurm, calls) = (root.join("bin"), root.join("slurm"), root.join("calls"));
        for d in [&bin, &slurm, &calls, &root.join("tools")] {
            std::fs::create_dir(d).unwrap();
        }
        write_exe(&bin.join("sbatch"), FAKE_SBATCH);
        write_exe(&bin.join("srun"), FAKE_SRUN);
        wrapper(&bin.join("adkit"), "path");
        let chosen = root.join("tools").join("my adkit");
        wrapper(&chosen, "chosen");
        std::fs::write(root.join(SPEC_NAME), SPEC).unwrap();
        Bed {
            _tmp: tmp,
            root,
            bin,
            chosen,
            slurm,
            calls,
        }
    }

    /// `program args` in the submit folder with the fakes first on PATH,
    /// no Slurm or campaign variables inherited, and `env` set.
    fn run(&self, program: &Path, args: &[&str], env: &[(&str, &str)]) -> Output {
        let path = format!(
            "{}:{}",
            self.bin.display(),
            std::env::var("PATH").unwrap_or_default()
        );
        let mut c = Command::new(program);
        c.args(args).current_dir(&self.root);
        for (k, _) in std::env::vars() {
            if k.starts_with("SLURM_")
                || k.starts_with("SBATCH")
                || ["ADKIT", "ADKIT_THREADS", "SHARDS", "OUT", "CPUS_PER_TASK"]
                    .contains(&k.as_str())
                || k == "RAYON_NUM_THREADS"
            {
                c.env_remove(k);
            }
        }
        c.env("PATH", path)
            .env("FAKE_SLURM", &self.slurm)
            .env("CALLS", &self.calls);
        for (k, v) in env {
            c.env(k, v);
        }
        c.output().unwrap()
    }

    /// One `adkit sweep` of the spec: its text table and --out folder.
    fn single(&self) -> (Vec<u8>, PathBuf) {
        let out = self.root.join("single");
        let mut a = vec!["sweep", SPEC_NAME, "--quiet", "--out", "single"];
        a.extend(SETS);
        let o = Command::new(env!("CARGO_BIN_EXE_adkit"))
            .args(&a)
            .current_dir(&self.root)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o));
        (o.stdout, out)
    }

    /// The arguments every shard must get, as given.
    fn shard_args() -> Vec<String> {
        let mut v = vec!["sweep".to_string(), SPEC_NAME.to_string()];
        v.extend(SETS.iter().map(|s| s.to_string()));
        v
    }
}

/// Checks the logged calls of a campaign of `n` shards into `out`: shard K
/// got the study's arguments as given, then `--shard K/N --out OUT/shard-K
/// --quiet`, with `threads`; then one merge of shards 0..N-1 into
/// OUT/merged; every call by the binary tagged `tag`.
fn check_calls(bed: &Bed, n: usize, out: &str, tag: &str, threads: &str) {
    let calls = calls(&bed.calls);
    assert_eq!(calls.len(), n + 1, "{n} shards and a merge");
    let args = Bed::shard_args();
    let mut shards: Vec<&Call> = calls.iter().filter(|c| c.args[1] != "merge").collect();
    shards.sort_by_key(|c| c.args.clone());
    for (k, c) in shards.iter().enumerate() {
        assert_eq!(c.tag, tag, "shard {k}: the binary ADKIT= chose");
        assert_eq!(c.threads, threads, "shard {k}: threads");
        let mut want = args.clone();
        want.extend([
            "--shard".to_string(),
            format!("{k}/{n}"),
            "--out".to_string(),
            format!("{out}/shard-{k}"),
            "--quiet".to_string(),
        ]);
        assert_eq!(c.args, want, "shard {k}: its arguments as given");
    }
    let merge = calls.iter().find(|c| c.args[1] == "merge").unwrap();
    assert_eq!(merge.tag, tag, "the merge: the binary ADKIT= chose");
    let mut want: Vec<String> = vec!["sweep".into(), "merge".into()];
    want.extend((0..n).map(|k| format!("{out}/shard-{k}")));
    want.extend(["--out".to_string(), format!("{out}/merged")]);
    assert_eq!(merge.args, want, "the merge's arguments");
}

#[test]
fn the_slurm_array_and_its_dependent_merge_equal_one_run() {
    let bed = Bed::new();
    let (single_text, single) = bed.single();
    let mut args: Vec<&str> = vec!["sweep", SPEC_NAME];
    args.extend(SETS);
    let chosen = bed.chosen.to_str().unwrap();
    let o = bed.run(
        &script("slurm-submit.sh"),
        &args,
        &[
            ("ADKIT", chosen),
            ("SHARDS", "3"),
            ("CPUS_PER_TASK", "2"),
            ("OUT", "camp"),
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(
        said.contains("job array 100") && said.contains("merge: job 101"),
        "{said}"
    );
    for k in 0..3 {
        let log = std::fs::read_to_string(bed.root.join(format!("slurm-100_{k}.out"))).unwrap();
        assert!(log.is_empty(), "task {k} said: {log}");
    }
    assert_eq!(
        std::fs::read_to_string(bed.slurm.join("100.rc")).unwrap(),
        "0\n"
    );
    assert_eq!(
        std::fs::read_to_string(bed.slurm.join("101.rc")).unwrap(),
        "0\n"
    );
    // The merge job's output is the one run's table, its folder the one
    // run's folder.
    assert_eq!(
        std::fs::read(bed.root.join("slurm-101.out")).unwrap(),
        single_text
    );
    assert_eq!(folder(&bed.root.join("camp/merged")), folder(&single));
    check_calls(&bed, 3, "camp", "chosen", "2");
    // srun ran every step, the tasks' with their CPUs again.
    let mut sruns: Vec<String> = std::fs::read_dir(&bed.slurm)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("srun.")
        })
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect();
    sruns.sort();
    assert_eq!(sruns.len(), 4, "{sruns:?}");
    let with_cpus = |s: &&String| s.starts_with("--ntasks=1\n--cpus-per-task=2\n");
    assert_eq!(sruns.iter().filter(with_cpus).count(), 3, "{sruns:?}");
    assert!(
        sruns
            .iter()
            .any(|s| s.starts_with("--ntasks=1\n") && s.contains("\nmerge\n")),
        "{sruns:?}"
    );
}

#[test]
fn slurm_scripts_refuse_a_wrong_array_and_a_failed_shard_cancels_the_merge() {
    let bed = Bed::new();
    let sbatch = bed.bin.join("sbatch");
    let chosen = bed.chosen.to_str().unwrap();
    // An array from 1: task K would not be shard K.
    let o = bed.run(
        &sbatch,
        &[
            "--array=1-3",
            script("slurm-array.sh").to_str().unwrap(),
            "sweep",
            SPEC_NAME,
        ],
        &[("ADKIT", chosen)],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        std::fs::read_to_string(bed.slurm.join("100.rc")).unwrap(),
        "1\n"
    );
    let log = std::fs::read_to_string(bed.root.join("slurm-100_1.out")).unwrap();
    assert!(log.contains("--array=0-2"), "{log}");
    // SHARDS not the array's task count.
    let o = bed.run(
        &sbatch,
        &[
            "--array=0-1",
            script("slurm-array.sh").to_str().unwrap(),
            "sweep",
        ],
        &[("ADKIT", chosen), ("SHARDS", "3")],
    );
    assert!(o.status.success(), "{}", text(&o));
    let log = std::fs::read_to_string(bed.root.join("slurm-101_0.out")).unwrap();
    assert!(log.contains("--array=0-2 for SHARDS=3"), "{log}");
    // Not an array at all, or not a study.
    let o = bed.run(
        &sbatch,
        &[script("slurm-array.sh").to_str().unwrap(), "sweep"],
        &[],
    );
    assert!(o.status.success());
    let log = std::fs::read_to_string(bed.root.join("slurm-102.out")).unwrap();
    assert!(log.contains("not a job array task"), "{log}");
    let o = bed.run(&script("slurm-submit.sh"), &["report"], &[]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("montecarlo or sweep"), "{}", text(&o));
    assert!(calls(&bed.calls).is_empty(), "nothing ran adkit");
    // A shard that fails (bad input): the merge job never runs.
    let o = bed.run(
        &script("slurm-submit.sh"),
        &["sweep", SPEC_NAME, "--set", "gyro.no_such_key=1"],
        &[("ADKIT", chosen), ("SHARDS", "2")],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        std::fs::read_to_string(bed.slurm.join("103.rc")).unwrap(),
        "1\n"
    );
    assert_eq!(
        std::fs::read_to_string(bed.slurm.join("104.rc")).unwrap(),
        "cancelled\n"
    );
    let log = std::fs::read_to_string(bed.root.join("slurm-103_0.out")).unwrap();
    assert!(log.contains("no_such_key"), "{log}");
    let c = calls(&bed.calls);
    assert_eq!(c.len(), 2, "two shards ran, no merge");
    assert!(c.iter().all(|c| c.tag == "chosen" && c.threads == "1"));
}

#[test]
fn the_local_loop_runs_adkit_from_path_by_default() {
    let bed = Bed::new();
    let (single_text, single) = bed.single();
    let mut args: Vec<&str> = vec!["sweep", SPEC_NAME];
    args.extend(SETS);
    let o = bed.run(
        &script("run-local.sh"),
        &args,
        &[("SHARDS", "2"), ("OUT", "local")],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(o.stdout, single_text);
    assert_eq!(folder(&bed.root.join("local/merged")), folder(&single));
    check_calls(&bed, 2, "local", "path", "");
    let o = bed.run(&script("run-local.sh"), &["sweep"], &[("SHARDS", "0")]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("SHARDS=0"), "{}", text(&o));
}

/// A one-line `key: [...]` list of the YAML (JSON form) in `doc`.
fn yaml_list(doc: &str, key: &str) -> Vec<String> {
    let line = doc
        .lines()
        .map(str::trim)
        .find_map(|l| l.strip_prefix(&format!("{key}: ")))
        .unwrap_or_else(|| panic!("no one-line {key}: in {doc}"));
    serde_json::from_str(line).unwrap_or_else(|e| panic!("{key}: {line}: {e}"))
}

/// The `- { name: X, value: "Y" }` entries of the YAML's env in `doc`.
fn yaml_env(doc: &str) -> Vec<(String, String)> {
    doc.lines()
        .filter_map(|l| l.trim().strip_prefix("- { name: "))
        .filter_map(|l| {
            let (name, rest) = l.split_once(", value: ")?;
            let value = rest.strip_suffix(" }")?;
            Some((name.to_string(), serde_json::from_str(value).ok()?))
        })
        .collect()
}

#[test]
fn the_kubernetes_indexed_job_runs_the_same_shards_and_merge() {
    let bed = Bed::new();
    let (single_text, single) = bed.single();
    let yaml = std::fs::read_to_string(script("k8s-indexed-job.yaml")).unwrap();
    let docs: Vec<&str> = yaml.split("\n---\n").collect();
    assert_eq!(docs.len(), 2, "the shards' indexed job, then the merge job");
    let (shards, merge) = (docs[0], docs[1]);
    assert!(shards.contains("completionMode: Indexed") && shards.contains("stage: shards"));
    assert!(merge.contains("stage: merge"));
    // The same env and args in both; completions = SHARDS.
    let env = yaml_env(shards);
    assert_eq!(env, yaml_env(merge), "one env");
    let value = |k: &str| env.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone());
    assert_eq!(value("ADKIT").as_deref(), Some("adkit"));
    let n = value("SHARDS").unwrap();
    assert!(
        shards.contains(&format!("completions: {n}\n")),
        "completions = SHARDS = {n}"
    );
    assert!(value("OUT").is_some());
    let args = yaml_list(shards, "args");
    assert_eq!(args, yaml_list(merge, "args"), "one args");
    assert!(
        ["sweep", "montecarlo"].contains(&args[0].as_str()),
        "{args:?}"
    );
    // Run the commands here: the args of this test's sweep, 2 shards.
    for doc in [shards, merge] {
        let cmd = yaml_list(doc, "command");
        assert!(
            !cmd.iter().chain(&args).any(|c| c.contains("$(")),
            "Kubernetes would expand $(...): {cmd:?}"
        );
    }
    let run = |doc: &str, index: Option<usize>| {
        let cmd = yaml_list(doc, "command");
        assert_eq!(&cmd[..2], ["sh", "-c"]);
        let mut a: Vec<String> = cmd[1..].to_vec();
        a.extend(Bed::shard_args());
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        let i = index.map(|k| k.to_string()).unwrap_or_default();
        let mut e = vec![
            ("ADKIT", bed.chosen.to_str().unwrap()),
            ("SHARDS", "2"),
            ("OUT", "k8s"),
        ];
        if index.is_some() {
            e.push(("JOB_COMPLETION_INDEX", &i));
        }
        let o = bed.run(Path::new(&cmd[0]), &a, &e);
        assert!(o.status.success(), "{}", text(&o));
        o
    };
    for k in 0..2 {
        run(shards, Some(k));
    }
    let o = run(merge, None);
    assert_eq!(o.stdout, single_text);
    assert_eq!(folder(&bed.root.join("k8s/merged")), folder(&single));
    check_calls(&bed, 2, "k8s", "chosen", "");
}

#[test]
fn the_readme_shows_the_scripts_as_they_are_called() {
    let readme = std::fs::read_to_string(campaign_dir().join("README.md")).unwrap();
    for needle in [
        "slurm-submit.sh sweep",
        "run-local.sh sweep",
        "adkit sweep merge",
        "--array=0-",
        "CPUS_PER_TASK",
        "ADKIT=",
        "JOB_COMPLETION_INDEX",
    ] {
        assert!(readme.contains(needle), "README.md: {needle:?}");
    }
    for s in ["slurm-array.sh", "slurm-submit.sh", "run-local.sh"] {
        let t = std::fs::read_to_string(script(s)).unwrap();
        assert!(t.contains("\"$@\""), "{s} passes its arguments on");
        assert!(
            t.contains("ADKIT=${ADKIT:-adkit}"),
            "{s}: ADKIT= chooses the binary"
        );
        assert!(
            !t.lines().any(|l| l.starts_with("#SBATCH --cpus-per-task")),
            "{s}: no fixed CPU count"
        );
    }
}
