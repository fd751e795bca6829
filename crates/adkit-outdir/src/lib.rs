//! Atomic output folders: every folder adkit writes (`--out DIR` of the
//! command line, `adkit.report(...)` of the Python package) goes through
//! [`write_out_dir`].
//!
//! The files are written into a fresh staging folder made under an
//! unpredictable name beside the target (created exclusively, files created
//! new, so no planted link is followed), which then replaces the target by a
//! rename. A `.adkit-manifest.json` lists each file's size and SHA-256; an
//! existing folder is replaced only when it is empty or holds nothing but
//! unchanged files of its manifest, unless `force` is given. The target must
//! not be a symbolic link.
//!
//! A process that ends on a signal can undo its write first: the write
//! phase of every [`write_out_dir`] under way is kept in a registry, and
//! [`interrupt_cleanup`] (called by the command line's SIGINT/SIGTERM
//! handler; this library installs no handler) removes the staging folders
//! and puts back a replaced folder that was already moved into one.
#![warn(missing_docs)]

use std::collections::HashMap;
use std::ffi::OsString;
use std::fs;
use std::io::{ErrorKind, Write};
use std::path::{Component, Path, PathBuf};
use std::sync::{Mutex, MutexGuard, PoisonError};
use std::time::{Duration, SystemTime};

use adkit_report::OutputFile;
use sha2::{Digest, Sha256};

/// Why an output folder cannot be written: one line naming the folder (or
/// file) and the reason. The command line reports it as bad input (exit 2).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OutDirError(pub String);

impl std::error::Error for OutDirError {}

impl std::fmt::Display for OutDirError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// The manifest every output folder holds: each file adkit wrote there,
/// with its size and SHA-256. A folder is replaced without `--force` only
/// when it holds exactly these files, unchanged (or a subset of them).
pub const MANIFEST: &str = ".adkit-manifest.json";

/// The marker inside a staging folder (`.NAME.adkit-tmp-XXXXXX`); it names
/// the process that owns the folder and never reaches the output.
const STAGING_MARKER: &str = ".adkit-staging";
const STAGING_TAG: &str = ".adkit-tmp-";
/// Older versions moved the replaced folder to `.NAME.adkit-old-PID`.
const LEGACY_OLD_TAG: &str = ".adkit-old-";
/// A staging folder whose owner cannot be shown dead is stale after a day
/// (a run keeps its staging folder for the seconds its writing takes).
const STALE_AGE: Duration = Duration::from_secs(24 * 3600);
/// A staging folder of this host whose owner is dead is stale only after
/// this long when its marker does not record the owner's start time (older
/// versions' markers: a PID alone is not proof, it may have been reused).
const DEAD_OWNER_AGE: Duration = Duration::from_secs(10 * 60);
/// File extensions older versions wrote into their staging and replaced
/// folders (and the `.adkit-report` marker).
const LEGACY_EXTENSIONS: [&str; 8] = [
    "csv",
    "json",
    "svg",
    "png",
    "html",
    "md",
    "toml",
    "adkit-report",
];
/// How many offending names an error lists.
const LISTED: usize = 8;

/// An output folder: its parent and its last component.
struct Target {
    parent: PathBuf,
    name: OsString,
    path: PathBuf,
}

fn target(dir: &Path) -> Result<Target, OutDirError> {
    match dir.components().next_back() {
        Some(Component::Normal(n)) => {
            let parent = match dir.parent() {
                Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
                _ => PathBuf::from("."),
            };
            Ok(Target {
                path: parent.join(n),
                parent,
                name: n.to_owned(),
            })
        }
        _ => Err(OutDirError(format!(
            "output folder {}: give a folder name (the folder is replaced as a whole)",
            dir.display()
        ))),
    }
}

/// Checks, before any work is done, that `dir` can be written: absent (its
/// nearest existing ancestor a writable folder), or a real folder (not a
/// link) in a writable parent that is empty, holds only what adkit wrote
/// there (its manifest), or `force` is given.
pub fn check_out_dir(dir: &Path, force: bool) -> Result<(), OutDirError> {
    check_target(dir, &target(dir)?, force).map(drop)
}

/// [`check_out_dir`]; true when the folder exists.
fn check_target(dir: &Path, t: &Target, force: bool) -> Result<bool, OutDirError> {
    match fs::symlink_metadata(&t.path) {
        Ok(m) if m.file_type().is_symlink() => Err(OutDirError(format!(
            "output folder {} is a symbolic link: adkit does not write through links; give the folder it points to, or remove the link",
            dir.display()
        ))),
        Ok(m) if !m.is_dir() => Err(OutDirError(format!(
            "output folder {} exists and is not a folder",
            dir.display()
        ))),
        Ok(_) => {
            probe_writable(dir, &t.parent)?;
            if !force {
                refuse_foreign(dir, &t.path)?;
            }
            Ok(true)
        }
        Err(e) if missing(&e) => {
            let mut a = t.parent.as_path();
            loop {
                match fs::metadata(a) {
                    Ok(m) if m.is_dir() => break,
                    Ok(_) => {
                        return Err(OutDirError(format!(
                            "cannot create output folder {}: {} is not a folder",
                            dir.display(),
                            a.display()
                        )))
                    }
                    Err(e) if missing(&e) && a != Path::new(".") => {
                        a = match a.parent() {
                            Some(p) if !p.as_os_str().is_empty() => p,
                            _ => Path::new("."),
                        };
                    }
                    Err(e) => {
                        return Err(OutDirError(format!(
                            "cannot create output folder {}: {}: {e}",
                            dir.display(),
                            a.display()
                        )))
                    }
                }
            }
            probe_writable(dir, a)?;
            Ok(false)
        }
        Err(e) => Err(OutDirError(format!(
            "cannot read output folder {}: {e}",
            dir.display()
        ))),
    }
}

/// True when the error says a path (or one of its ancestors) is absent.
fn missing(e: &std::io::Error) -> bool {
    matches!(e.kind(), ErrorKind::NotFound | ErrorKind::NotADirectory)
}

/// Creates and removes an empty folder in `folder`. The error names
/// `folder` (where adkit could not create its staging folder) and the
/// reason, not the randomly named probe. Under the registry's lock, so that
/// [`interrupt_cleanup`] never leaves a probe behind.
fn probe_writable(dir: &Path, folder: &Path) -> Result<(), OutDirError> {
    let _reg = registry();
    tempfile::Builder::new()
        .prefix(".adkit-probe-")
        .tempdir_in(folder)
        .map(drop)
        .map_err(|e| not_writable(dir, folder, &e))
}

/// "cannot write output folder DIR: cannot create a folder in FOLDER:
/// REASON", for a folder in which adkit cannot create its staging folder.
fn not_writable(dir: &Path, folder: &Path, e: &std::io::Error) -> OutDirError {
    OutDirError(format!(
        "cannot write output folder {}: cannot create a folder in {}: {}",
        dir.display(),
        folder.display(),
        reason(e)
    ))
}

/// The reason of an I/O error without the path `tempfile` appends to it
/// (`... at path "DIR/.adkit-probe-XXXX"`: a random name that would mean
/// nothing to the reader).
fn reason(e: &std::io::Error) -> String {
    if let Some(code) = e.raw_os_error() {
        return std::io::Error::from_raw_os_error(code).to_string();
    }
    let s = e.to_string();
    match s.split_once(" at path ") {
        Some((r, _)) => r.to_string(),
        None => s,
    }
}

/// The files the manifest of `folder` lists: name to (size, SHA-256 hex).
/// None when it is absent, not a regular file, or not a manifest.
fn read_manifest(folder: &Path) -> Option<HashMap<String, (u64, String)>> {
    let p = folder.join(MANIFEST);
    if !fs::symlink_metadata(&p).ok()?.is_file() {
        return None;
    }
    let v: serde_json::Value = serde_json::from_slice(&fs::read(&p).ok()?).ok()?;
    v["files"]
        .as_array()?
        .iter()
        .map(|f| {
            Some((
                f["name"].as_str()?.to_string(),
                (f["bytes"].as_u64()?, f["sha256"].as_str()?.to_string()),
            ))
        })
        .collect()
}

fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Refuses a non-empty folder holding anything its manifest does not list
/// with the same size and hash, naming those entries.
fn refuse_foreign(dir: &Path, folder: &Path) -> Result<(), OutDirError> {
    let unreadable = |e: std::io::Error| {
        OutDirError(format!("cannot read output folder {}: {e}", dir.display()))
    };
    let mut entries = Vec::new();
    for e in fs::read_dir(folder).map_err(unreadable)? {
        let e = e.map_err(unreadable)?;
        entries.push((e.file_name(), e.file_type().map_err(unreadable)?));
    }
    if entries.is_empty() {
        return Ok(());
    }
    entries.sort_by(|a, b| a.0.cmp(&b.0));
    let manifest = read_manifest(folder);
    let mut problems = Vec::new();
    for (name, ft) in &entries {
        let shown = name.to_string_lossy();
        if manifest.is_some() && name == MANIFEST {
            continue;
        }
        if ft.is_dir() {
            problems.push(format!("{shown}/"));
            continue;
        }
        let listed = manifest
            .as_ref()
            .and_then(|m| m.get(name.to_str()?))
            .filter(|_| ft.is_file());
        match listed {
            None => problems.push(shown.into_owned()),
            Some((bytes, sha)) => {
                let p = folder.join(name);
                let data = fs::read(&p).map_err(|e| {
                    OutDirError(format!(
                        "cannot read output folder {}: {}: {e}",
                        dir.display(),
                        p.display()
                    ))
                })?;
                if data.len() as u64 != *bytes || sha256_hex(&data) != *sha {
                    problems.push(format!("{shown} (modified)"));
                }
            }
        }
    }
    if problems.is_empty() {
        return Ok(());
    }
    let more = problems.len().saturating_sub(LISTED);
    problems.truncate(LISTED);
    let mut list = problems.join(", ");
    if more > 0 {
        list.push_str(&format!(" and {more} more"));
    }
    let what = if manifest.is_some() {
        "holds files adkit did not write there, or changed since"
    } else {
        "was not written by adkit (it has no valid .adkit-manifest.json) and holds"
    };
    Err(OutDirError(format!(
        "output folder {} {what}: {list}; use --force to replace the folder and delete them",
        dir.display()
    )))
}

/// A file name that stays inside the output folder.
fn check_file_name(name: &str) -> Result<(), OutDirError> {
    let mut c = Path::new(name).components();
    let plain = matches!((c.next(), c.next()), (Some(Component::Normal(n)), None) if n == name)
        && !name.contains(['/', '\\'])
        && name != MANIFEST;
    if plain {
        Ok(())
    } else {
        Err(OutDirError(format!(
            "output file {name:?} is not a plain file name (a name in the scenario that becomes a file name must not hold / or \\)"
        )))
    }
}

/// Creates `path` (never through an existing file or link) with `bytes`.
fn create_new(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut f = fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)?;
    f.write_all(bytes)
}

/// Writes `files` and their manifest as the whole folder `dir`, all or
/// nothing. They are written into a fresh staging folder made under an
/// unpredictable name in the parent (created exclusively, files created
/// new, so no planted link is followed), which then replaces `dir` by a
/// rename. An existing `dir` must pass [`check_out_dir`] (checked again
/// here). Stale staging folders of killed runs in the parent are removed
/// first.
///
/// Each step that creates or moves something is taken under the lock of
/// the registry [`interrupt_cleanup`] reads, so that a signal handler
/// calling it sees either the state before the step or the state after.
pub fn write_out_dir(dir: &Path, files: &[OutputFile], force: bool) -> Result<(), OutDirError> {
    let t = target(dir)?;
    for f in files {
        check_file_name(&f.name)?;
    }
    check_target(dir, &t, force)?;
    fs::create_dir_all(&t.parent).map_err(|e| {
        OutDirError(format!(
            "cannot create output folder {}: {}: {e}",
            dir.display(),
            t.parent.display()
        ))
    })?;
    clean_stale(&t.parent);
    let cant_write = |e: std::io::Error| {
        OutDirError(format!("cannot write output folder {}: {e}", dir.display()))
    };
    let mut staging = Staging::create(&t).map_err(|e| not_writable(dir, &t.parent, &e))?;
    let marker = marker_text(&Owner::this_process());
    staging
        .step(|p| create_new(&p.staging.join(STAGING_MARKER), marker.as_bytes()))
        .map_err(cant_write)?;
    test_pause();
    let new = staging.path.join("new");
    staging.step(|_| fs::create_dir(&new)).map_err(cant_write)?;
    let mut listed = Vec::with_capacity(files.len());
    for f in files {
        staging
            .step(|_| create_new(&new.join(&f.name), &f.bytes))
            .map_err(|e| {
                OutDirError(format!(
                    "cannot write output folder {}: {}: {e}",
                    dir.display(),
                    f.name
                ))
            })?;
        listed.push(serde_json::json!({
            "name": f.name,
            "bytes": f.bytes.len(),
            "sha256": sha256_hex(&f.bytes),
        }));
    }
    let manifest = serde_json::json!({
        "written_by": concat!("adkit ", env!("CARGO_PKG_VERSION")),
        "files": listed,
    });
    let manifest =
        serde_json::to_string_pretty(&manifest).map_err(|e| OutDirError(e.to_string()))? + "\n";
    staging
        .step(|_| create_new(&new.join(MANIFEST), manifest.as_bytes()))
        .map_err(cant_write)?;
    // Again: the folder may have changed while the results were computed.
    let exists = check_target(dir, &t, force)?;
    if exists {
        staging
            .step(|p| {
                fs::rename(&p.target, p.staging.join("old"))?;
                p.state = WriteState::OldMoved;
                Ok(())
            })
            .map_err(|e: std::io::Error| {
                OutDirError(format!(
                    "cannot replace output folder {}: {e}",
                    dir.display()
                ))
            })?;
        test_pause();
    }
    let moved = staging.step(|p| {
        fs::rename(&new, &p.target)?;
        p.state = WriteState::Done;
        Ok(())
    });
    if let Err(e) = moved {
        // The replaced folder is moved back (or, when it cannot be, kept in
        // the staging folder, which the message then names).
        let kept = staging
            .undo_now()
            .err()
            .map_or(String::new(), |k| format!("; {k}"));
        return Err(OutDirError(format!(
            "cannot move the results into {}: {e}{kept}",
            dir.display()
        )));
    }
    // Dropping the staging folder removes the marker and the replaced folder.
    drop(staging);
    Ok(())
}

/// Testing hook: when the environment variable `ADKIT_OUTDIR_TEST_PAUSE_MS`
/// holds a number of milliseconds (at most 60 000), [`write_out_dir`] sleeps
/// that long after the staging folder is created and again after the
/// replaced folder was moved into it, so that a test can interrupt a write
/// at those points. Not for any other use.
fn test_pause() {
    if let Some(ms) = std::env::var("ADKIT_OUTDIR_TEST_PAUSE_MS")
        .ok()
        .and_then(|v| v.trim().parse::<u64>().ok())
    {
        std::thread::sleep(Duration::from_millis(ms.min(60_000)));
    }
}

/// How far a write has gone.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum WriteState {
    /// The staging folder exists; the target is untouched.
    Staged,
    /// The target that existed was moved to `STAGING/old`.
    OldMoved,
    /// The new folder is in place; the staging folder holds the replaced one.
    Done,
}

/// The write phase of one [`write_out_dir`] under way.
#[derive(Debug)]
struct Phase {
    id: u64,
    staging: PathBuf,
    target: PathBuf,
    state: WriteState,
}

/// Every write phase under way in this process.
struct Registry {
    next_id: u64,
    phases: Vec<Phase>,
}

static REGISTRY: Mutex<Registry> = Mutex::new(Registry {
    next_id: 0,
    phases: Vec::new(),
});

/// The registry, locked (a panic elsewhere while it was held leaves it
/// usable: every step leaves it consistent).
fn registry() -> MutexGuard<'static, Registry> {
    REGISTRY.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Undoes a write phase: puts a replaced folder back where it was (when it
/// was moved into the staging folder and the new one is not in place), then
/// removes the staging folder. A replaced folder that cannot be put back
/// (its place was taken, or the rename fails) is left in the staging folder,
/// which is kept: the error names it.
fn undo(p: &Phase) -> Result<(), OutDirError> {
    if p.state == WriteState::OldMoved {
        let old = p.staging.join("old");
        let back = if fs::symlink_metadata(&p.target).is_ok() {
            Err(format!("{} exists again", p.target.display()))
        } else {
            fs::rename(&old, &p.target).map_err(|e| e.to_string())
        };
        if let Err(why) = back {
            return Err(OutDirError(format!(
                "the previous output folder {} could not be put back ({why}); it is in {}",
                p.target.display(),
                old.display()
            )));
        }
    }
    match fs::remove_dir_all(&p.staging) {
        Err(e) if !missing(&e) => Err(OutDirError(format!(
            "cannot remove the staging folder {}: {e}",
            p.staging.display()
        ))),
        _ => Ok(()),
    }
}

/// A staging folder registered in [`REGISTRY`]; dropping it undoes the
/// write phase (all of it after an error, only the staging folder after
/// success).
struct Staging {
    id: u64,
    path: PathBuf,
}

impl Staging {
    /// Creates `.NAME.adkit-tmp-XXXXXX` beside the target and registers it,
    /// under the registry's lock.
    fn create(t: &Target) -> std::io::Result<Staging> {
        let mut reg = registry();
        let path = tempfile::Builder::new()
            .prefix(&format!(".{}{STAGING_TAG}", t.name.to_string_lossy()))
            .tempdir_in(&t.parent)?
            .keep();
        reg.next_id += 1;
        let id = reg.next_id;
        reg.phases.push(Phase {
            id,
            staging: path.clone(),
            target: t.path.clone(),
            state: WriteState::Staged,
        });
        Ok(Staging { id, path })
    }

    /// Runs `f` on this write's phase under the registry's lock.
    fn step<T>(&self, f: impl FnOnce(&mut Phase) -> std::io::Result<T>) -> std::io::Result<T> {
        let mut reg = registry();
        match reg.phases.iter_mut().find(|p| p.id == self.id) {
            Some(p) => f(p),
            None => Err(std::io::Error::other("the staging folder was removed")),
        }
    }

    /// Undoes the write phase now ([`undo`]) and unregisters it.
    fn undo_now(&mut self) -> Result<(), OutDirError> {
        let mut reg = registry();
        match reg.phases.iter().position(|p| p.id == self.id) {
            Some(i) => undo(&reg.phases.swap_remove(i)),
            None => Ok(()),
        }
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        // A replaced folder that cannot be put back stays in the staging
        // folder; the next run's `clean_stale` moves it back when it can.
        let _ = self.undo_now();
    }
}

/// For a signal handler that is about to end the process (SIGINT,
/// SIGTERM): undoes every [`write_out_dir`] under way in this process,
/// removing its staging folder and, when the folder it replaces was already
/// moved into the staging folder, putting that back first. A write whose
/// new folder is already in place keeps it (only its staging folder, with
/// the replaced folder, is removed).
///
/// It waits for the step under way (a rename, a file created) to finish and
/// then keeps the registry locked for good: a write still running in this
/// process stops at its next step, waiting, and none can start. Call it
/// only just before the process ends (re-raise the signal). It must not be
/// called from inside a signal handler proper (it takes a lock and touches
/// the file system): call it from a thread that receives the signals, such
/// as `signal-hook`'s `Signals` iterator. This library installs no handler.
///
/// An error names a staging folder it had to keep, because the previous
/// folder could not be put back (it is then inside it), or could not remove.
pub fn interrupt_cleanup() -> Result<(), OutDirError> {
    let mut reg = registry();
    let errors: Vec<String> = reg
        .phases
        .drain(..)
        .filter_map(|p| undo(&p).err().map(|e| e.0))
        .collect();
    // Held until the process ends: no write moves anything after this.
    std::mem::forget(reg);
    if errors.is_empty() {
        Ok(())
    } else {
        Err(OutDirError(errors.join("; ")))
    }
}

/// Removes the staging folders in `parent` that killed runs left behind,
/// only those provably adkit's and stale:
/// - `.NAME.adkit-tmp-*` holding this version's marker: at once when it
///   was written on this host (same host name, boot and PID namespace) by a
///   process now provably dead (no `/proc/PID`, or one with another start
///   time: the PID was reused); when the marker records no start time
///   (older versions), written on this host by a process that is dead more
///   than 10 minutes ago; in any case more than a day ago (the folder may
///   be shared between hosts or containers, whose PIDs this host cannot
///   see). A replaced folder found in it whose NAME is absent is moved back
///   first;
/// - older versions' `.NAME.adkit-tmp-PID` and `.NAME.adkit-old-PID`
///   holding only regular files with names adkit writes, older than a day.
///
/// Links are never followed (a link is not a folder here, and
/// `remove_dir_all` removes links, not their targets). Errors are ignored.
fn clean_stale(parent: &Path) {
    let Ok(entries) = fs::read_dir(parent) else {
        return;
    };
    for e in entries.flatten() {
        let file_name = e.file_name();
        let Some(name) = file_name.to_str() else {
            continue;
        };
        let path = e.path();
        if !name.starts_with('.')
            || !(name.contains(STAGING_TAG) || name.contains(LEGACY_OLD_TAG))
            || !fs::symlink_metadata(&path).is_ok_and(|m| m.is_dir())
        {
            continue;
        }
        if let Some(owner) = staging_owner(&path) {
            if is_stale(&owner, &path.join(STAGING_MARKER)) {
                let target = name[1..]
                    .rsplit_once(STAGING_TAG)
                    .map(|(n, _)| parent.join(n));
                let old = path.join("old");
                if let Some(target) = target {
                    if fs::symlink_metadata(&old).is_ok_and(|m| m.is_dir())
                        && fs::symlink_metadata(&target).is_err()
                    {
                        let _ = fs::rename(&old, &target);
                    }
                }
                let _ = fs::remove_dir_all(&path);
            }
        } else if legacy_owner(name).is_some() {
            let flat = fs::read_dir(&path).is_ok_and(|d| {
                d.flatten().all(|f| {
                    f.file_type().is_ok_and(|t| t.is_file())
                        && f.file_name().to_str().is_some_and(legacy_file_name)
                })
            });
            if flat && age(&path).is_some_and(|a| a > STALE_AGE) {
                let _ = fs::remove_dir_all(&path);
            }
        }
    }
}

/// The process that owns a staging folder, as its marker records it.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Owner {
    pid: u32,
    /// Its host name (None: not recorded).
    host: Option<String>,
    /// Its start time, field 22 of `/proc/PID/stat` (clock ticks after
    /// boot); None in older versions' markers, or where it cannot be read.
    start: Option<u64>,
    /// The host's boot (`/proc/sys/kernel/random/boot_id`).
    boot: Option<String>,
    /// The owner's PID namespace (the link `/proc/self/ns/pid`): PIDs of
    /// another namespace on the same host (a container) are not visible.
    pidns: Option<String>,
}

impl Owner {
    fn this_process() -> Owner {
        let pid = std::process::id();
        Owner {
            pid,
            host: Some(hostname()),
            start: start_time(pid),
            boot: boot_id(),
            pidns: pid_namespace(),
        }
    }
}

/// The marker text: `adkit staging folder`, then `pid=` and `host=` lines
/// (all that older versions wrote and read), then `start=`, `boot=` and
/// `pidns=` lines for those known.
fn marker_text(o: &Owner) -> String {
    let mut s = format!("adkit staging folder\npid={}\n", o.pid);
    if let Some(h) = &o.host {
        s.push_str(&format!("host={h}\n"));
    }
    if let Some(t) = o.start {
        s.push_str(&format!("start={t}\n"));
    }
    if let Some(b) = &o.boot {
        s.push_str(&format!("boot={b}\n"));
    }
    if let Some(n) = &o.pidns {
        s.push_str(&format!("pidns={n}\n"));
    }
    s
}

/// The owner in the marker of a staging folder of this version (older
/// versions' markers give only PID and host).
fn staging_owner(folder: &Path) -> Option<Owner> {
    let p = folder.join(STAGING_MARKER);
    let m = fs::symlink_metadata(&p).ok()?;
    if !m.is_file() || m.len() > 512 {
        return None;
    }
    let text = fs::read_to_string(&p).ok()?;
    let rest = text.strip_prefix("adkit staging folder\npid=")?;
    let mut lines = rest.lines();
    let pid = lines.next()?.trim_end().parse().ok()?;
    let host = lines
        .next()
        .and_then(|l| l.strip_prefix("host="))
        .map(|h| h.trim_end().to_string());
    let mut owner = Owner {
        pid,
        host,
        start: None,
        boot: None,
        pidns: None,
    };
    for l in lines {
        let l = l.trim_end();
        if let Some(v) = l.strip_prefix("start=") {
            owner.start = v.parse().ok();
        } else if let Some(v) = l.strip_prefix("boot=") {
            owner.boot = Some(v.to_string());
        } else if let Some(v) = l.strip_prefix("pidns=") {
            owner.pidns = Some(v.to_string());
        }
    }
    Some(owner)
}

/// The start time of process `pid`: field 22 of `/proc/PID/stat`, in clock
/// ticks after boot (None when it cannot be read).
fn start_time(pid: u32) -> Option<u64> {
    let stat = fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Field 2, the command name in parentheses, may hold spaces and ')'.
    let (_, after) = stat.rsplit_once(')')?;
    after.split_whitespace().nth(22 - 3)?.parse().ok()
}

/// A short single-line value read from a file or link (None otherwise).
fn one_line(s: &str) -> Option<String> {
    let s = s.trim();
    (!s.is_empty() && s.len() <= 64 && !s.contains(['\n', '\r'])).then(|| s.to_string())
}

/// This host's boot ID (None when it cannot be read).
fn boot_id() -> Option<String> {
    one_line(&fs::read_to_string("/proc/sys/kernel/random/boot_id").ok()?)
}

/// This process's PID namespace, e.g. `pid:[4026531836]` (None when it
/// cannot be read).
fn pid_namespace() -> Option<String> {
    one_line(fs::read_link("/proc/self/ns/pid").ok()?.to_str()?)
}

/// This host's name (`unknown` when it cannot be read), as recorded in a
/// staging marker.
fn hostname() -> String {
    ["/proc/sys/kernel/hostname", "/etc/hostname"]
        .iter()
        .find_map(|p| {
            let h = fs::read_to_string(p).ok()?;
            let h = h.trim();
            (!h.is_empty() && h.len() <= 255 && !h.contains(['\n', '\r'])).then(|| h.to_string())
        })
        .unwrap_or_else(|| "unknown".into())
}

/// True for the file names older versions wrote into their staging and
/// replaced folders.
fn legacy_file_name(name: &str) -> bool {
    name == ".adkit-report"
        || name
            .rsplit_once('.')
            .is_some_and(|(stem, ext)| !stem.is_empty() && LEGACY_EXTENSIONS.contains(&ext))
}

/// How long ago `path` was last modified (None: unknown or in the future).
fn age(path: &Path) -> Option<Duration> {
    fs::symlink_metadata(path)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| SystemTime::now().duration_since(t).ok())
}

/// The PID of an older version's `.NAME.adkit-tmp-PID` or `.NAME.adkit-old-PID`.
fn legacy_owner(name: &str) -> Option<u32> {
    [STAGING_TAG, LEGACY_OLD_TAG].iter().find_map(|tag| {
        let (stem, pid) = name[1..].rsplit_once(tag)?;
        (!stem.is_empty() && !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()))
            .then(|| pid.parse().ok())
            .flatten()
    })
}

/// True when `path` (the marker) was last modified more than
/// [`STALE_AGE`] ago, or `owner` ran on this host and is provably dead:
/// with a recorded start time, when the same boot and PID namespace are
/// recorded (or none is) and `/proc/PID` is absent or is a process with
/// another start time; without one (older versions), when `/proc/PID` is
/// absent, PID is not this process and `path` was last modified more than
/// [`DEAD_OWNER_AGE`] ago.
fn is_stale(owner: &Owner, path: &Path) -> bool {
    let Some(age) = age(path) else {
        return false;
    };
    if age > STALE_AGE {
        return true;
    }
    let here = hostname();
    let same_host = here != "unknown" && owner.host.as_deref() == Some(here.as_str());
    if !same_host || !Path::new("/proc/self").is_dir() {
        return false;
    }
    let proc_dir = PathBuf::from(format!("/proc/{}", owner.pid));
    let Some(start) = owner.start else {
        let dead = owner.pid != std::process::id() && !proc_dir.exists();
        return dead && age > DEAD_OWNER_AGE;
    };
    // The same PIDs only in the same boot and PID namespace.
    let same = |recorded: &Option<String>, ours: Option<String>| match recorded {
        None => true,
        Some(r) => ours.as_ref() == Some(r),
    };
    if !same(&owner.boot, boot_id()) || !same(&owner.pidns, pid_namespace()) {
        return false;
    }
    match fs::symlink_metadata(&proc_dir) {
        Err(e) if missing(&e) => true,
        Err(_) => false,
        // Alive unless its start time, read, differs (PID reuse).
        Ok(_) => start_time(owner.pid).is_some_and(|t| t != start),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_plain_names_stay_in_the_folder() {
        for ok in [
            "index.html",
            "covariance_no-gap.csv",
            "keepout_roll+30_winter.csv",
            "a..b",
        ] {
            assert!(check_file_name(ok).is_ok(), "{ok}");
        }
        for bad in ["", ".", "..", "a/b", "../x", "/etc/x", "a\\b", MANIFEST] {
            assert!(check_file_name(bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn legacy_staging_names_give_their_pid() {
        assert_eq!(legacy_owner(".rep.adkit-tmp-123"), Some(123));
        assert_eq!(legacy_owner(".rep.adkit-old-45"), Some(45));
        assert_eq!(legacy_owner(".a.b.adkit-tmp-7"), Some(7));
        for no in [
            ".rep.adkit-tmp-",
            ".rep.adkit-tmp-12a",
            ".adkit-tmp-12",
            ".rep.adkit-tmp-Ab3xYz",
        ] {
            assert_eq!(legacy_owner(no), None, "{no}");
        }
    }

    #[test]
    fn markers_give_pid_and_host_and_legacy_names_are_adkits() {
        let d = tempfile::tempdir().unwrap();
        let f = d.path();
        fs::write(
            f.join(STAGING_MARKER),
            "adkit staging folder\npid=12\nhost=node7\n",
        )
        .unwrap();
        let old_marker = |pid, host: Option<&str>| Owner {
            pid,
            host: host.map(str::to_string),
            start: None,
            boot: None,
            pidns: None,
        };
        assert_eq!(staging_owner(f), Some(old_marker(12, Some("node7"))));
        fs::write(f.join(STAGING_MARKER), "adkit staging folder\npid=12\n").unwrap();
        assert_eq!(staging_owner(f), Some(old_marker(12, None)));
        assert!(!hostname().is_empty() && !hostname().contains('\n'));
        for ok in [
            "index.html",
            "a.csv",
            "results.json",
            ".adkit-report",
            "x.toml",
        ] {
            assert!(legacy_file_name(ok), "{ok}");
        }
        for no in ["ch1.tex", "notes.txt", "csv", ".csv", "a.CSV"] {
            assert!(!legacy_file_name(no), "{no}");
        }
        // An older version's fresh marker (no start time) of this host whose
        // owner is dead is not yet stale; one of another host is not stale
        // until it is a day old.
        let m = f.join(STAGING_MARKER);
        let dead = u32::MAX - 1;
        let here = hostname();
        let is_stale = |pid, host: Option<&str>, m: &Path| is_stale(&old_marker(pid, host), m);
        assert!(!is_stale(dead, Some(&here), &m));
        let set_age = |secs: u64| {
            fs::File::options()
                .write(true)
                .open(&m)
                .unwrap()
                .set_modified(SystemTime::now() - Duration::from_secs(secs))
                .unwrap();
        };
        set_age(11 * 60);
        assert!(is_stale(dead, Some(&here), &m));
        assert!(!is_stale(dead, Some("another-host"), &m));
        assert!(!is_stale(dead, None, &m));
        assert!(!is_stale(std::process::id(), Some(&here), &m));
        set_age(25 * 3600);
        assert!(is_stale(dead, Some("another-host"), &m));
    }

    #[test]
    fn a_provably_dead_owner_is_stale_at_once() {
        let d = tempfile::tempdir().unwrap();
        let m = d.path().join(STAGING_MARKER);
        let me = Owner::this_process();
        assert!(me.start.is_some(), "this host has /proc/PID/stat");
        // The marker records all it reads back.
        fs::write(&m, marker_text(&me)).unwrap();
        assert_eq!(staging_owner(d.path()), Some(me.clone()));
        let stale = |o: &Owner| {
            fs::write(&m, marker_text(o)).unwrap();
            is_stale(&staging_owner(d.path()).unwrap(), &m)
        };
        // A dead PID on this host: stale at once (the marker is fresh).
        let dead = Owner {
            pid: u32::MAX - 1,
            ..me.clone()
        };
        assert!(stale(&dead));
        // ... but not that of another host, boot or PID namespace.
        for other in [
            Owner {
                host: Some("another-host".into()),
                ..dead.clone()
            },
            Owner {
                host: None,
                ..dead.clone()
            },
            Owner {
                boot: Some("another-boot".into()),
                ..dead.clone()
            },
            Owner {
                pidns: Some("pid:[1]".into()),
                ..dead.clone()
            },
        ] {
            assert!(!stale(&other), "{other:?}");
        }
        // A live process: not stale with its start time, stale with another
        // (its PID was reused after the owner died).
        let mut child = std::process::Command::new("sleep")
            .arg("30")
            .spawn()
            .unwrap();
        let live = Owner {
            pid: child.id(),
            start: start_time(child.id()),
            ..me.clone()
        };
        let live_start = live.start.unwrap();
        assert!(!stale(&live));
        assert!(!stale(&me), "this process, alive");
        assert!(stale(&Owner {
            start: Some(live_start + 1),
            ..live.clone()
        }));
        assert!(stale(&Owner {
            start: Some(me.start.unwrap() + 1),
            ..me.clone()
        }));
        child.kill().unwrap();
        child.wait().unwrap();
        assert!(stale(&live), "its owner has ended");
        // An older version's marker (no start time) keeps the 10-minute rule.
        let old = Owner {
            start: None,
            boot: None,
            pidns: None,
            ..dead.clone()
        };
        assert!(!stale(&old));
    }

    #[test]
    fn clean_stale_removes_a_dead_owners_folder_at_once_and_puts_back_the_old_one() {
        let d = tempfile::tempdir().unwrap();
        let rep = d.path().join("rep");
        let dead = Owner {
            pid: u32::MAX - 1,
            ..Owner::this_process()
        };
        let staging = d.path().join(".rep.adkit-tmp-AbC123");
        fs::create_dir_all(staging.join("old")).unwrap();
        fs::create_dir_all(staging.join("new")).unwrap();
        fs::write(staging.join("old/a.csv"), "previous").unwrap();
        fs::write(staging.join(STAGING_MARKER), marker_text(&dead)).unwrap();
        // A live owner's (this process's) is kept.
        let live = d.path().join(".other.adkit-tmp-XyZ789");
        fs::create_dir(&live).unwrap();
        fs::write(
            live.join(STAGING_MARKER),
            marker_text(&Owner::this_process()),
        )
        .unwrap();
        clean_stale(d.path());
        assert!(!staging.exists());
        assert_eq!(fs::read_to_string(rep.join("a.csv")).unwrap(), "previous");
        assert!(live.is_dir());
    }

    #[test]
    fn undo_puts_the_replaced_folder_back_and_removes_staging() {
        let d = tempfile::tempdir().unwrap();
        let rep = d.path().join("rep");
        let staging = d.path().join(".rep.adkit-tmp-q1w2e3");
        fs::create_dir_all(staging.join("old")).unwrap();
        fs::create_dir_all(staging.join("new")).unwrap();
        fs::write(staging.join("old/a.csv"), "previous").unwrap();
        let mut p = Phase {
            id: 0,
            staging: staging.clone(),
            target: rep.clone(),
            state: WriteState::OldMoved,
        };
        // Its place taken: the previous folder stays in staging, named.
        fs::create_dir(&rep).unwrap();
        let e = undo(&p).unwrap_err();
        assert!(e.0.contains("could not be put back"), "{e}");
        assert!(e.0.contains(&staging.join("old").display().to_string()));
        assert!(staging.join("old/a.csv").is_file());
        fs::remove_dir(&rep).unwrap();
        undo(&p).unwrap();
        assert!(!staging.exists());
        assert_eq!(fs::read_to_string(rep.join("a.csv")).unwrap(), "previous");
        // Staged only, or done: the target is left as it is.
        for state in [WriteState::Staged, WriteState::Done] {
            fs::create_dir_all(staging.join("old")).unwrap();
            p.state = state;
            undo(&p).unwrap();
            assert!(!staging.exists());
            assert!(rep.join("a.csv").is_file());
        }
    }

    #[test]
    fn a_write_leaves_no_staging_folder_and_no_registered_phase() {
        let d = tempfile::tempdir().unwrap();
        let rep = d.path().join("rep");
        for _ in 0..2 {
            write_out_dir(&rep, &[OutputFile::text("a.csv", "1\n".into())], false).unwrap();
        }
        let names: Vec<_> = fs::read_dir(d.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["rep"]);
        let reg = registry();
        assert!(!reg.phases.iter().any(|p| p.target == rep));
    }

    #[test]
    fn an_unwritable_folder_is_named_not_the_probe() {
        let d = tempfile::tempdir().unwrap();
        // A plain file where the folder should be: nothing can be created in it.
        let file = d.path().join("plain-file");
        fs::write(&file, "x").unwrap();
        let e = probe_writable(Path::new("out/rep"), &file).unwrap_err();
        assert!(
            e.0.starts_with("cannot write output folder out/rep: "),
            "{e}"
        );
        assert!(e.0.contains(&format!("in {}: ", file.display())), "{e}");
        assert!(!e.0.contains(".adkit-probe-"), "{e}");
        assert!(e.0.contains("os error"), "{e}");
    }

    #[test]
    fn the_last_component_is_the_folder() {
        let t = target(Path::new("a/b/rep/")).unwrap();
        assert_eq!(
            (t.parent, t.name),
            (PathBuf::from("a/b"), OsString::from("rep"))
        );
        assert_eq!(target(Path::new("rep")).unwrap().parent, PathBuf::from("."));
        for bad in [".", "..", "/", "a/.."] {
            assert!(target(Path::new(bad)).is_err(), "{bad}");
        }
    }
}
