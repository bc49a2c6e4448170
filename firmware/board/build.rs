//! Links the C side of the image: botlab's core (libbotlab_core.a) and the board
//! shim (libbotlab_board.a, with the generated config), cross-compiled by
//! firmware/Makefile into BOTLAB_BOARD_LIB_DIR, plus newlib's libm and libgcc for
//! the float functions the core calls (docs/firmware.md, "The image").
use std::{env, fs, path::PathBuf, process::Command};

fn gcc_print(arg: &str) -> PathBuf {
    let out = Command::new("arm-none-eabi-gcc")
        .args(["-mcpu=cortex-m0plus", "-mthumb", arg])
        .output()
        .expect("arm-none-eabi-gcc (make arm-toolchain)");
    PathBuf::from(String::from_utf8(out.stdout).unwrap().trim())
}

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").unwrap());
    fs::copy("memory.x", out.join("memory.x")).unwrap();
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    let board_dir = env::var("BOTLAB_BOARD_LIB_DIR")
        .expect("BOTLAB_BOARD_LIB_DIR: build the image with `make firmware` (firmware/Makefile sets it)");
    println!("cargo:rerun-if-env-changed=BOTLAB_BOARD_LIB_DIR");
    for lib in ["libbotlab_board.a", "libbotlab_core.a"] {
        println!("cargo:rerun-if-changed={board_dir}/{lib}");
    }
    println!("cargo:rustc-link-search=native={board_dir}");
    println!("cargo:rustc-link-lib=static=botlab_board");
    println!("cargo:rustc-link-lib=static=botlab_core");
    let libm = gcc_print("-print-file-name=libm.a");
    let libgcc = gcc_print("-print-libgcc-file-name");
    println!("cargo:rustc-link-search=native={}", libm.parent().unwrap().display());
    println!("cargo:rustc-link-search=native={}", libgcc.parent().unwrap().display());
    println!("cargo:rustc-link-lib=static=m");
    println!("cargo:rustc-link-lib=static=gcc");
    // The commit the status topic reports: firmware/Makefile passes it (from git;
    // "unknown" in a tree without git), so a new commit rebuilds the image.
    println!("cargo:rerun-if-env-changed=BOTLAB_FW_COMMIT");
    let commit = env::var("BOTLAB_FW_COMMIT").unwrap_or_else(|_| "unknown".into());
    println!("cargo:rustc-env=BOTLAB_FW_COMMIT={commit}");
}
