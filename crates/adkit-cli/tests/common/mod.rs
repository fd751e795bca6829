//! Helpers every CLI test file shares (each test file is its own crate,
//! and uses some of them).
#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Output};

/// `adkit ARGS`, waited for.
pub fn adkit(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_adkit"))
        .args(args)
        .output()
        .expect("run adkit")
}

/// Its standard error as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Writes `text` to `dir/name`; returns the path as text.
pub fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}
