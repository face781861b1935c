//! The core builds `#![no_std]` (no std anywhere in its dependency graph) and without alloc.

use std::path::Path;
use std::process::Command;

#[test]
fn core_links_into_a_no_std_crate_with_its_own_panic_handler() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let manifest = root.join("tests/no_std/Cargo.toml");
    let target_dir = root.join("target/no_std");
    let out = Command::new(env!("CARGO"))
        .args(["build", "--quiet", "--manifest-path"])
        .arg(&manifest)
        .arg("--target-dir")
        .arg(&target_dir)
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "the no_std crate does not build:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
