//! An X server of a test's own (Xvfb, which scripts/setup.sh installs) and
//! the viewer run under it with validation on: shared by tests/view.rs and
//! tests/view_fps.rs.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};

/// An X server of our own, killed when dropped.
pub struct Xvfb {
    child: Child,
    pub display: String,
}

impl Xvfb {
    pub fn start() -> Xvfb {
        let mut child = Command::new("Xvfb")
            .args(["-displayfd", "1", "-screen", "0", "1280x1024x24", "-nolisten", "tcp"])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap_or_else(|e| {
                panic!(
                    "cannot start Xvfb ({e}): the viewer's tests need it; scripts/setup.sh installs it (package xvfb)"
                )
            });
        let mut line = String::new();
        let stdout = child.stdout.take().expect("piped");
        BufReader::new(stdout)
            .read_line(&mut line)
            .expect("Xvfb writes its display number");
        let n: u32 = line
            .trim()
            .parse()
            .unwrap_or_else(|_| panic!("Xvfb gave {line:?} as its display"));
        Xvfb {
            child,
            display: format!(":{n}"),
        }
    }

    pub fn command(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("DISPLAY", &self.display).env_remove("WAYLAND_DISPLAY");
        c
    }

    /// Runs the viewer with validation on and waits for it.
    pub fn view(&self, args: &[&str], cwd: &Path) -> Output {
        let o = self
            .command(env!("CARGO_BIN_EXE_cubeflect"))
            .arg("view")
            .args(args)
            .args(["--validate", "--no-vsync"])
            .current_dir(cwd)
            .output()
            .expect("the binary runs");
        assert!(
            o.status.success(),
            "view {args:?} failed ({}):\n{}",
            o.status,
            String::from_utf8_lossy(&o.stderr)
        );
        o
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The number in `title` right after `key`.
pub fn number_after(title: &str, key: &str) -> f64 {
    let at = title.find(key).unwrap_or_else(|| panic!("{key:?} in {title}")) + key.len();
    let digits: String = title[at..]
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.')
        .collect();
    digits
        .parse()
        .unwrap_or_else(|_| panic!("a number after {key:?} in {title}"))
}

/// Runs a script on two_mirrors.toml at 160x120 (overlay off) and returns
/// the final window title.
pub fn two_mirrors_session(x: &Xvfb, dir: &Path, script: &str, extra: &[&str]) -> String {
    let path = dir.join("keys.txt");
    std::fs::write(&path, script).unwrap();
    let scene = super::repo().join("scenes/two_mirrors.toml");
    let mut args = vec![scene.to_str().unwrap(), "--size", "160x120", "--no-overlay", "--script"];
    args.push(path.to_str().unwrap());
    args.extend_from_slice(extra);
    let o = x.view(&args, dir);
    String::from_utf8_lossy(&o.stdout).into_owned()
}
