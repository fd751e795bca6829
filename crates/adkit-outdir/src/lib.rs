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
#![warn(missing_docs)]

use std::collections::HashMap;
use std::ffi::OsString;
use std::fs;
use std::io::{ErrorKind, Write};
use std::path::{Component, Path, PathBuf};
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
/// this long (a PID alone is not proof: the folder may be shared).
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
/// reason, not the randomly named probe.
fn probe_writable(dir: &Path, folder: &Path) -> Result<(), OutDirError> {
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
    let tmp = tempfile::Builder::new()
        .prefix(&format!(".{}{STAGING_TAG}", t.name.to_string_lossy()))
        .tempdir_in(&t.parent)
        .map_err(|e| not_writable(dir, &t.parent, &e))?;
    let marker = format!(
        "adkit staging folder\npid={}\nhost={}\n",
        std::process::id(),
        hostname()
    );
    create_new(&tmp.path().join(STAGING_MARKER), marker.as_bytes()).map_err(cant_write)?;
    let new = tmp.path().join("new");
    fs::create_dir(&new).map_err(cant_write)?;
    let mut listed = Vec::with_capacity(files.len());
    for f in files {
        create_new(&new.join(&f.name), &f.bytes).map_err(|e| {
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
    create_new(
        &new.join(MANIFEST),
        (serde_json::to_string_pretty(&manifest).map_err(|e| OutDirError(e.to_string()))? + "\n")
            .as_bytes(),
    )
    .map_err(cant_write)?;
    // Again: the folder may have changed while the results were computed.
    let exists = check_target(dir, &t, force)?;
    let old = tmp.path().join("old");
    if exists {
        fs::rename(&t.path, &old).map_err(|e| {
            OutDirError(format!(
                "cannot replace output folder {}: {e}",
                dir.display()
            ))
        })?;
    }
    if let Err(e) = fs::rename(&new, &t.path) {
        if exists {
            let _ = fs::rename(&old, &t.path);
        }
        return Err(OutDirError(format!(
            "cannot move the results into {}: {e}",
            dir.display()
        )));
    }
    // Dropping the staging folder removes the marker and the replaced folder.
    drop(tmp);
    Ok(())
}

/// Removes the staging folders in `parent` that killed runs left behind,
/// only those provably adkit's and stale:
/// - `.NAME.adkit-tmp-*` holding this version's marker, either written on
///   this host by a process that is dead, more than 10 minutes ago, or more
///   than a day ago (the folder may be shared between hosts or containers,
///   whose PIDs this host cannot see); a replaced folder found in it whose
///   NAME is absent is moved back first;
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
        if let Some((pid, host)) = staging_owner(&path) {
            if is_stale(pid, host.as_deref(), &path.join(STAGING_MARKER)) {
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

/// The owner PID and host (None: not recorded) in the marker of a staging
/// folder of this version.
fn staging_owner(folder: &Path) -> Option<(u32, Option<String>)> {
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
    Some((pid, host))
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

/// True when `path` was last modified more than [`STALE_AGE`] ago, or
/// `host` is this host, `pid` (not this process) is shown dead there and
/// `path` was last modified more than [`DEAD_OWNER_AGE`] ago.
fn is_stale(pid: u32, host: Option<&str>, path: &Path) -> bool {
    let Some(age) = age(path) else {
        return false;
    };
    if age > STALE_AGE {
        return true;
    }
    let here = hostname();
    let same_host = here != "unknown" && host == Some(here.as_str());
    let dead = pid != std::process::id()
        && Path::new("/proc/self").is_dir()
        && !Path::new(&format!("/proc/{pid}")).exists();
    same_host && dead && age > DEAD_OWNER_AGE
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
        assert_eq!(staging_owner(f), Some((12, Some("node7".into()))));
        fs::write(f.join(STAGING_MARKER), "adkit staging folder\npid=12\n").unwrap();
        assert_eq!(staging_owner(f), Some((12, None)));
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
        // A fresh marker of this host whose owner is dead is not yet stale;
        // one of another host is not stale until it is a day old.
        let m = f.join(STAGING_MARKER);
        let dead = u32::MAX - 1;
        let here = hostname();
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
