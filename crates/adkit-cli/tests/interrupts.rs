//! The real `adkit` binary when it is interrupted or its `--out` folder is
//! wrong: SIGINT and SIGTERM undo the output folder being written and end
//! the process by that signal; the next run removes a killed run's staging
//! folder at once; `montecarlo merge` refuses an `--out` that overlaps an
//! input; an unwritable folder is named (not adkit's probe).
//!
//! The write phase is held open with the testing hook
//! `ADKIT_OUTDIR_TEST_PAUSE_MS` of `adkit-outdir` (a sleep after the
//! staging folder is created and another after the replaced folder was
//! moved into it).

use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{adkit, stderr};

/// `adkit ARGS` in the background, its write phase paused `pause_ms` at
/// each of the hook's two points. SIGINT is set back to its default action
/// in the child: the test runner may itself run as a shell's background
/// job, which starts with SIGINT ignored, and adkit keeps an ignored
/// SIGINT ignored (`a_sigint_the_parent_ignores_stays_ignored`).
fn spawn_paused(args: &[&str], pause_ms: u64) -> Child {
    use std::os::unix::process::CommandExt;
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_adkit"));
    // SAFETY: between fork and exec only `signal`, which is
    // async-signal-safe, is called.
    unsafe {
        cmd.pre_exec(|| {
            libc::signal(libc::SIGINT, libc::SIG_DFL);
            Ok(())
        });
    }
    cmd.args(args)
        .env("ADKIT_OUTDIR_TEST_PAUSE_MS", pause_ms.to_string())
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run adkit")
}

/// Sends `signal` (`TERM`, `INT`, `KILL`) to `child` with /bin/kill.
fn kill(child: &Child, signal: &str) {
    let st = Command::new("kill")
        .arg(format!("-{signal}"))
        .arg(child.id().to_string())
        .status()
        .expect("run kill");
    assert!(st.success(), "kill -{signal} {}", child.id());
}

/// Waits for `child` (at most 60 s: it is killed then) and its stderr.
fn wait(mut child: Child) -> (ExitStatus, String) {
    let t0 = Instant::now();
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            let mut err = String::new();
            if let Some(mut e) = child.stderr.take() {
                use std::io::Read;
                let _ = e.read_to_string(&mut err);
            }
            return (st, err);
        }
        if t0.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("adkit did not end within 60 s");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The staging folders `.NAME.adkit-tmp-*` in `parent`.
fn staging_folders(parent: &Path, name: &str) -> Vec<PathBuf> {
    let prefix = format!(".{name}.adkit-tmp-");
    let mut v: Vec<PathBuf> = std::fs::read_dir(parent)
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
        .map(|e| e.path())
        .collect();
    v.sort();
    v
}

/// Polls (at most 30 s) until `found` gives a path, and returns it.
fn poll(what: &str, found: impl Fn() -> Option<PathBuf>) -> PathBuf {
    let t0 = Instant::now();
    loop {
        if let Some(p) = found() {
            return p;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "{what} did not appear within 30 s"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Every file of `dir` (a flat folder) with its bytes.
fn contents(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

const SIGINT: i32 = 2;
const SIGTERM: i32 = 15;

/// `adkit keepout --out DIR` interrupted by `signal` while its staging
/// folder exists (before anything was moved): the process dies by that
/// signal and no staging folder remains.
fn interrupt_while_staging(signal: &str, number: i32) {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("ko");
    let child = spawn_paused(&["keepout", "--out", out.to_str().unwrap()], 30_000);
    let staging = poll("the staging folder", || {
        staging_folders(d.path(), "ko").into_iter().next()
    });
    // The marker is written before the pause.
    poll("the staging marker", || {
        Some(staging.join(".adkit-staging")).filter(|m| m.is_file())
    });
    kill(&child, signal);
    let (st, err) = wait(child);
    assert_eq!(st.signal(), Some(number), "{st:?}: {err}");
    assert!(
        staging_folders(d.path(), "ko").is_empty(),
        "{:?} left",
        staging_folders(d.path(), "ko")
    );
    assert!(!out.exists(), "nothing was written");
}

#[test]
fn sigterm_while_writing_removes_the_staging_folder_and_ends_by_sigterm() {
    interrupt_while_staging("TERM", SIGTERM);
}

#[test]
fn sigint_while_writing_removes_the_staging_folder_and_ends_by_sigint() {
    interrupt_while_staging("INT", SIGINT);
}

#[test]
fn a_signal_after_the_old_folder_was_moved_puts_it_back() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("ko");
    let o = adkit(&["keepout", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let before = contents(&out);
    assert!(before.len() > 3);
    // The first pause (after staging) is waited out; the second holds the
    // write with the previous folder in STAGING/old.
    let child = spawn_paused(&["keepout", "--out", out.to_str().unwrap()], 3_000);
    let old = poll("the replaced folder in staging", || {
        staging_folders(d.path(), "ko")
            .into_iter()
            .map(|s| s.join("old"))
            .find(|o| o.is_dir())
    });
    assert!(!out.exists(), "the previous folder was moved away");
    kill(&child, "TERM");
    let (st, err) = wait(child);
    assert_eq!(st.signal(), Some(SIGTERM), "{st:?}: {err}");
    assert!(!old.exists());
    assert!(staging_folders(d.path(), "ko").is_empty());
    assert_eq!(
        contents(&out),
        before,
        "the previous folder is back, intact"
    );
}

#[test]
fn a_signal_outside_the_write_phase_ends_the_process_promptly() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("mc");
    for (signal, number) in [("TERM", SIGTERM), ("INT", SIGINT)] {
        // Minutes of Monte Carlo: interrupted while it computes.
        let child = spawn_paused(
            &[
                "montecarlo",
                "--runs",
                "100000",
                "--quiet",
                "--out",
                out.to_str().unwrap(),
            ],
            30_000,
        );
        std::thread::sleep(Duration::from_millis(500));
        let t0 = Instant::now();
        kill(&child, signal);
        let (st, err) = wait(child);
        assert_eq!(st.signal(), Some(number), "{st:?}: {err}");
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "ended {:?} after the signal",
            t0.elapsed()
        );
        assert!(!out.exists());
        assert!(staging_folders(d.path(), "mc").is_empty());
    }
}

#[test]
fn a_sigint_the_parent_ignores_stays_ignored() {
    // As a script's background job: SIGINT ignored (`trap '' INT`, kept
    // across exec). adkit does not take it over; the write completes.
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("ko");
    let child = Command::new("sh")
        .arg("-c")
        .arg("trap '' INT; exec \"$0\" keepout --out \"$1\"")
        .arg(env!("CARGO_BIN_EXE_adkit"))
        .arg(&out)
        .env("ADKIT_OUTDIR_TEST_PAUSE_MS", "1000")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run sh");
    poll("the staging folder", || {
        staging_folders(d.path(), "ko").into_iter().next()
    });
    kill(&child, "INT");
    let (st, err) = wait(child);
    assert!(st.success(), "{st:?}: {err}");
    assert!(out.join(".adkit-manifest.json").is_file());
    assert!(staging_folders(d.path(), "ko").is_empty());
}

#[test]
fn the_next_run_removes_a_killed_runs_staging_folder_at_once() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("ko");
    let child = spawn_paused(&["keepout", "--out", out.to_str().unwrap()], 30_000);
    let staging = poll("the staging folder", || {
        staging_folders(d.path(), "ko")
            .into_iter()
            .find(|s| s.join(".adkit-staging").is_file())
    });
    // SIGKILL: no cleanup, the staging folder stays.
    kill(&child, "KILL");
    let (st, _) = wait(child);
    assert_eq!(st.signal(), Some(9));
    assert!(staging.is_dir());
    // Its owner is provably dead (no such process, or a reused PID with
    // another start time): the next run removes it, not 10 minutes later.
    let o = adkit(&["keepout", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!staging.exists(), "{} left", staging.display());
    assert!(out.join(".adkit-manifest.json").is_file());
}

#[test]
fn merge_refuses_an_out_folder_that_overlaps_an_input() {
    let d = tempfile::tempdir().unwrap();
    let base = [
        "montecarlo",
        "--runs",
        "8",
        "--set",
        "montecarlo.orbits=1",
        "--quiet",
    ];
    let mut dirs = Vec::new();
    for k in 0..2 {
        let dir = d.path().join(format!("s{k}"));
        let shard = format!("{k}/2");
        let mut a = base.to_vec();
        a.extend(["--shard", &shard, "--out", dir.to_str().unwrap()]);
        let o = adkit(&a);
        assert!(o.status.success(), "{}", stderr(&o));
        dirs.push(dir);
    }
    let (s0, s1) = (dirs[0].to_str().unwrap(), dirs[1].to_str().unwrap());
    let before = contents(&dirs[0]);
    let link = d.path().join("link");
    std::os::unix::fs::symlink(&dirs[0], &link).unwrap();
    let spelled = |rest: &str| d.path().join(rest).display().to_string();
    for (out, how, input) in [
        (s0.to_string(), "is", s0),
        (s1.to_string(), "is", s1),
        // Other spellings of the same folder.
        (spelled("./s0"), "is", s0),
        (spelled("not-yet/../s0"), "is", s0),
        (spelled("link"), "is", s0),
        // A folder that holds the inputs, and one inside an input.
        (d.path().display().to_string(), "contains", s0),
        (spelled("s1/merged"), "lies inside", s1),
        (spelled("link/new/deeper"), "lies inside", s0),
    ] {
        for force in [false, true] {
            let mut a = vec!["montecarlo", "merge", s0, s1, "--quiet", "--out", &out];
            if force {
                a.push("--force");
            }
            let o = adkit(&a);
            let e = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{a:?}: {e}");
            assert!(
                e.contains(&format!("--out {out}:"))
                    && e.contains(&format!("it {how} the input folder {input}")),
                "{a:?}: {e}"
            );
            assert_eq!(e.lines().count(), 1, "{e}");
            assert!(o.stdout.is_empty());
        }
    }
    assert_eq!(contents(&dirs[0]), before, "the shard is untouched");
    assert!(!d.path().join("not-yet").exists() && !d.path().join("s1/merged").exists());
    // A folder apart from them is written.
    let merged = d.path().join("merged");
    let o = adkit(&[
        "montecarlo",
        "merge",
        s0,
        s1,
        "--quiet",
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(merged.join("stats.json").is_file());
}

#[test]
fn an_unwritable_output_folder_is_named_not_the_probe() {
    // Root writes through permission bits; sysfs refuses new folders even to
    // root (EPERM). Skipped where /sys is absent or lets one be made.
    let sys = Path::new("/sys");
    let probe = sys.join("adkit-test-probe");
    if !sys.is_dir() || std::fs::create_dir(&probe).is_ok() {
        let _ = std::fs::remove_dir(&probe);
        eprintln!("skipped: /sys is absent or writable here");
        return;
    }
    for out in ["/sys/adkit-test-out", "/sys/adkit-test-out/deeper"] {
        let o = adkit(&["keepout", "--out", out]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{e}");
        assert!(
            e.contains(&format!(
                "cannot write output folder {out}: cannot create a folder in /sys: "
            )),
            "{e}"
        );
        assert!(e.contains("os error"), "{e}");
        assert!(!e.contains(".adkit-probe-"), "{e}");
        assert!(o.stdout.is_empty());
    }
}
