//! An installed `herd`: the binaries copied into a folder of their own (what `cargo
//! install` of `herding-tools` and `herding-services` into one root gives), run from an
//! empty working folder, with the source tree out of reach of what they load. The shipped
//! policy and the scenarios are embedded; the stage programs are found next to `herd`.
//!
//! The loaded part of each binary (its allocated ELF sections: code, constants, data)
//! must not name the build tree either, so that nothing it reads at run time can come
//! from there. (Debug information, not loaded, does name it.)

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::support::{exclusive, out_dir, programs};

/// The programs an installation holds.
const PROGRAMS: [&str; 8] = ["herd", "plant", "sensing", "defender", "controller", "monitor", "exchange", "observer"];

/// The byte ranges of the allocated sections (SHF_ALLOC) of a 64-bit little-endian ELF file.
fn loaded_sections(elf: &[u8]) -> Vec<(String, std::ops::Range<usize>)> {
    assert_eq!(&elf[..4], b"\x7fELF", "not an ELF file");
    assert_eq!((elf[4], elf[5]), (2, 1), "not a 64-bit little-endian ELF file");
    let u16_at = |at: usize| u16::from_le_bytes([elf[at], elf[at + 1]]) as usize;
    let u32_at = |at: usize| u32::from_le_bytes(elf[at..at + 4].try_into().unwrap()) as usize;
    let u64_at = |at: usize| u64::from_le_bytes(elf[at..at + 8].try_into().unwrap()) as usize;
    let (offset, size, count, names) = (u64_at(0x28), u16_at(0x3a), u16_at(0x3c), u16_at(0x3e));
    let header = |k: usize| offset + k * size;
    let name_table = u64_at(header(names) + 24);
    let name_of = |at: usize| {
        let start = name_table + at;
        let end = start + elf[start..].iter().position(|&b| b == 0).unwrap();
        String::from_utf8_lossy(&elf[start..end]).into_owned()
    };
    const SHF_ALLOC: u64 = 0x2;
    const SHT_NOBITS: usize = 8;
    (0..count)
        .map(header)
        .filter(|&h| u64_at(h + 8) as u64 & SHF_ALLOC != 0 && u32_at(h + 4) != SHT_NOBITS)
        .map(|h| (name_of(u32_at(h)), u64_at(h + 24)..u64_at(h + 24) + u64_at(h + 32)))
        .collect()
}

/// Where `needle` occurs in the loaded sections of `elf`, with the text around it.
fn mentions(elf: &[u8], needle: &[u8]) -> Vec<String> {
    let mut found = Vec::new();
    for (name, range) in loaded_sections(elf) {
        let bytes = &elf[range.clone()];
        for (at, window) in bytes.windows(needle.len()).enumerate() {
            if window == needle {
                let end = (at + needle.len() + 60).min(bytes.len());
                found.push(format!("{name}+{at}: {}", String::from_utf8_lossy(&bytes[at..end])));
            }
        }
    }
    found
}

/// The workspace root, as the build saw it.
fn build_tree() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").canonicalize().unwrap()
}

/// Copies the programs into `root/bin` and returns the installed `herd`.
fn install(root: &Path) -> PathBuf {
    let bin = root.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    for name in PROGRAMS {
        std::fs::copy(programs().join(name), bin.join(name)).unwrap_or_else(|e| panic!("copy {name}: {e}"));
    }
    bin.join("herd")
}

#[test]
fn the_loaded_part_of_every_program_names_no_path_of_the_build_tree() {
    let _guard = exclusive();
    let tree = build_tree();
    let needle = tree.to_string_lossy().into_owned();
    for name in PROGRAMS {
        let elf = std::fs::read(programs().join(name)).unwrap();
        assert!(loaded_sections(&elf).iter().any(|(s, _)| s == ".rodata"), "{name}: no .rodata section found");
        let found = mentions(&elf, needle.as_bytes());
        assert!(found.is_empty(), "{name} names the build tree {needle} in its loaded sections: {found:#?}");
    }
}

#[test]
fn an_installed_herd_simulates_and_runs_from_an_empty_folder() {
    let _guard = exclusive();
    let root = out_dir("installed");
    let herd = install(&root);
    let empty = root.join("work");
    std::fs::create_dir_all(&empty).unwrap();
    let run = |args: &[&str]| {
        let output =
            Command::new(&herd).args(args).current_dir(&empty).env_remove("CARGO_MANIFEST_DIR").output().unwrap();
        let text = format!(
            "herd {args:?}\nstdout:\n{}\nstderr:\n{}",
            String::from_utf8_lossy(&output.stdout),
            String::from_utf8_lossy(&output.stderr)
        );
        (output.status.code(), text)
    };
    // The shipped policy (embedded) decides; seed 0 of the train scenario is delivered.
    let (code, text) = run(&["sim", "--out", "sim"]);
    assert_eq!(code, Some(0), "{text}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(empty.join("sim/summary.json")).unwrap()).unwrap();
    assert_eq!((summary["outcome"].as_str(), summary["strategy"].as_str()), (Some("delivered"), Some("policy")));
    // The constellation: the stage programs come from the installation's folder.
    let (code, text) = run(&["run", "--steps", "30", "--out", "run"]);
    assert_eq!(code, Some(0), "{text}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(empty.join("run/summary.json")).unwrap()).unwrap();
    assert_eq!((summary["outcome"].as_str(), summary["steps"].as_u64()), (Some("step-limit"), Some(30)));
    let trajectory = std::fs::read_to_string(empty.join("run/trajectory.csv")).unwrap();
    assert_eq!(trajectory.lines().count(), 31, "a header and 30 steps");
}
