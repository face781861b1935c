//! The committed header is what cbindgen makes of the code today.
//!
//! After changing the C ABI, regenerate it with
//! `BC_BLESS=1 cargo test -p brown-conrady-ffi --test header`.

use std::path::Path;

#[test]
fn committed_header_matches_cbindgen_output() {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config =
        cbindgen::Config::from_file(crate_dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let bindings = cbindgen::Builder::new()
        .with_crate(crate_dir)
        .with_config(config)
        .generate()
        .expect("cbindgen generates the header");
    let mut generated = Vec::new();
    bindings.write(&mut generated);
    let generated = String::from_utf8(generated).expect("UTF-8 header");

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
