//! Build provenance: records the git commit the `invdyn` crate is built from, where the
//! build has one, so that `invdyn --version` and every `summary.json` can say it.
//!
//! Sets `INVDYN_GIT_COMMIT` (the full hash; absent outside a git checkout, e.g. from a
//! source archive, unless the variable is set for the build) and `INVDYN_VERSION_LINE`
//! ("0.1.0" or "0.1.0 (git 0123abcd...)").

use std::path::Path;
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    if !out.status.success() {
        return None;
    }
    let s = String::from_utf8(out.stdout).ok()?.trim().to_string();
    (!s.is_empty()).then_some(s)
}

fn main() {
    println!("cargo:rerun-if-env-changed=INVDYN_GIT_COMMIT");
    let from_env = std::env::var("INVDYN_GIT_COMMIT")
        .ok()
        .filter(|c| !c.is_empty());
    let commit = from_env.or_else(|| {
        // Rebuild when HEAD moves: HEAD itself, the branch it points to, packed refs.
        if let Some(dir) = git(&["rev-parse", "--absolute-git-dir"]) {
            let dir = Path::new(&dir);
            println!("cargo:rerun-if-changed={}", dir.join("HEAD").display());
            println!(
                "cargo:rerun-if-changed={}",
                dir.join("packed-refs").display()
            );
            if let Some(branch) = git(&["symbolic-ref", "-q", "HEAD"]) {
                println!("cargo:rerun-if-changed={}", dir.join(branch).display());
            }
        }
        git(&["rev-parse", "HEAD"])
    });
    let version = std::env::var("CARGO_PKG_VERSION").unwrap_or_default();
    let line = match &commit {
        Some(c) => {
            println!("cargo:rustc-env=INVDYN_GIT_COMMIT={c}");
            format!("{version} (git {c})")
        }
        None => version,
    };
    println!("cargo:rustc-env=INVDYN_VERSION_LINE={line}");
}
