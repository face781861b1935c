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

#[test]
fn the_header_reads_as_c_and_states_every_functions_thread_safety() {
    let header = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../include/brown_conrady.h"),
    )
    .expect("the committed header");
    for rust_syntax in ["[`", "`]", "# Safety", "# Thread", "//!"] {
        assert!(
            !header.contains(rust_syntax),
            "the header still has {rust_syntax:?}"
        );
    }
    let lines: Vec<&str> = header.lines().collect();
    let mut functions = 0;
    for (i, line) in lines.iter().enumerate() {
        let declares = !line.starts_with([' ', '#', '*', '/', '}'])
            && line.ends_with(");")
            && line.contains("bc_");
        if !declares {
            continue;
        }
        functions += 1;
        // The comment that ends on the line above, back to its "/**".
        let end = i.checked_sub(1).filter(|&e| lines[e].trim() == "*/");
        let end = end.unwrap_or_else(|| panic!("no comment above {line}"));
        let start = (0..end)
            .rev()
            .find(|&k| lines[k].trim() == "/**")
            .expect("an opening /**");
        let comment = lines[start..end].join("\n");
        assert!(
            comment.contains("@par Thread safety"),
            "no thread safety for {line}"
        );
    }
    assert!(functions >= 40, "found only {functions} declarations");
}
