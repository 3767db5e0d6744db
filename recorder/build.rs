//! Embeds the git revision of the source tree as `MINMAX_GIT_REVISION`
//! ("unknown" outside a git checkout or without git), for the recording's
//! metadata. `-dirty` marks a build from a tree with uncommitted changes to
//! tracked files; it reflects the state when build.rs last ran, which is
//! rerun on a commit or checkout (HEAD or a branch ref changing), not on
//! every edit, so that busy work trees do not rebuild the recorder all the
//! time.

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let output = Command::new("git").args(args).output().ok()?;
    if !output.status.success() {
        return None;
    }
    Some(String::from_utf8_lossy(&output.stdout).trim().to_string())
}

fn main() {
    let revision = git(&["rev-parse", "HEAD"]).unwrap_or_else(|| "unknown".to_string());
    let dirty = git(&["status", "--porcelain", "--untracked-files=no"])
        .is_some_and(|status| !status.is_empty());
    let suffix = if dirty { "-dirty" } else { "" };
    println!("cargo:rustc-env=MINMAX_GIT_REVISION={revision}{suffix}");
    if let Some(git_dir) = git(&["rev-parse", "--absolute-git-dir"]) {
        // Only existing paths: a missing one would rerun this every build.
        for path in ["HEAD", "packed-refs", "refs/heads"] {
            let path = format!("{git_dir}/{path}");
            if std::path::Path::new(&path).exists() {
                println!("cargo:rerun-if-changed={path}");
            }
        }
    }
    println!("cargo:rerun-if-changed=build.rs");
}
