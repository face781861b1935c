//! The committed header is what cbindgen makes of the code today.
//!
//! After changing the C ABI, regenerate it with
//! `BC_BLESS=1 cargo test -p brown-conrady-ffi --test header`.
//!
//! cbindgen runs from its own small crate (`ffi/header/`, its own workspace and target
//! directory) rather than as a dev-dependency: its dependencies would change the features of
//! crates that tract shares, so that the test build could not reuse the release build of the
//! README's first command.

use std::path::Path;
use std::process::Command;

#[test]
fn committed_header_matches_cbindgen_output() {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let target_dir = crate_dir.join("../target/header");
    let out = Command::new(env!("CARGO"))
        .args(["run", "--quiet", "--manifest-path"])
        .arg(crate_dir.join("header/Cargo.toml"))
        .arg("--target-dir")
        .arg(&target_dir)
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "cbindgen failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let generated = String::from_utf8(out.stdout).expect("UTF-8 header");

    let header = crate_dir.join("../include/brown_conrady.h");
    if std::env::var_os("BC_BLESS").is_some() {
        std::fs::write(&header, &generated).expect("write header");
        return;
    }
    let committed = std::fs::read_to_string(&header).unwrap_or_default();
    assert!(
        committed == generated,
        "include/brown_conrady.h drifted from ffi/src; regenerate it with \
         `BC_BLESS=1 cargo test -p brown-conrady-ffi --test header` and commit it.\n\
         --- generated ---\n{generated}"
    );
}
