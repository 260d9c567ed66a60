//! scripts/setup.sh takes bookworm-backports from the archive the machine
//! already uses for Debian 12 (no host named in the script): its mirror
//! lookup on scratch apt configurations, deb822 and one-line.

use std::path::Path;
use std::process::Command;

fn mirror(files: &[(&str, &str)]) -> (bool, String, String) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("sources.list.d")).unwrap();
    for (name, text) in files {
        std::fs::write(dir.path().join(name), text).unwrap();
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/setup.sh");
    let o = Command::new("bash")
        .arg(script)
        .arg("--print-mirror")
        .env("CUBEFLECT_APT_DIR", dir.path())
        .output()
        .unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn the_mirror_comes_from_a_deb822_bookworm_stanza() {
    let sources = "Types: deb\nURIs: http://mirror.example/debian-security\nSuites: bookworm-security\nComponents: main\n\n\
                   # a comment\nTypes: deb-src\nURIs: http://src.example/debian\nSuites: bookworm\nComponents: main\n\n\
                   Types: deb\nURIs: http://off.example/debian\nSuites: bookworm\nComponents: main\nEnabled: no\n\n\
                   Types: deb\nURIs: http://proxy.local:3142/debian http://other.example/debian\nSuites: bookworm bookworm-updates\n\
                   Components: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n";
    let (ok, out, err) = mirror(&[("sources.list.d/debian.sources", sources)]);
    assert!(ok, "{err}");
    assert_eq!(
        out,
        "http://proxy.local:3142/debian\t/usr/share/keyrings/debian-archive-keyring.gpg\n"
    );
}

#[test]
fn the_mirror_comes_from_a_one_line_entry_with_options() {
    let list = "# deb http://commented.example/debian bookworm main\n\
                deb-src http://src.example/debian bookworm main\n\
                deb http://security.example/debian-security bookworm-security main\n\
                deb [arch=amd64 signed-by=/k.gpg] http://mirror.internal/debian bookworm main contrib\n";
    let (ok, out, err) = mirror(&[("sources.list", list)]);
    assert!(ok, "{err}");
    assert_eq!(out, "http://mirror.internal/debian\t/k.gpg\n");
}

#[test]
fn no_debian_12_source_is_a_clear_error() {
    let (ok, out, err) = mirror(&[("sources.list", "deb http://deb.debian.org/debian trixie main\n")]);
    assert!(!ok && out.is_empty());
    assert!(err.contains("setup: no Debian 12 (bookworm) apt source in"), "{err}");
}

#[test]
fn third_party_sources_are_passed_over_and_the_first_debian_one_wins() {
    // Docker's bookworm suite has no "main"; two Debian stanzas in two files.
    let docker = "Types: deb\nURIs: https://download.docker.com/linux/debian\nSuites: bookworm\nComponents: stable\n";
    let first = "Types: deb\nURIs: http://first.example/debian\nSuites: bookworm\nComponents: main contrib\n";
    let second = "Types: deb\nURIs: http://second.example/debian\nSuites: bookworm\nComponents: main\n";
    let (ok, out, err) = mirror(&[
        ("sources.list.d/a-docker.sources", docker),
        ("sources.list.d/b-debian.sources", first),
        ("sources.list.d/c-debian.sources", second),
    ]);
    assert!(ok, "{err}");
    assert_eq!(
        out, "http://first.example/debian\t\n",
        "one line, the first Debian source"
    );
    // One-line: a third party's bookworm entry, and an unclosed option bracket.
    let list = "deb [arch=amd64 http://broken.example/debian bookworm main\n\
                deb https://download.docker.com/linux/debian bookworm stable\n\
                deb http://plain.example/debian bookworm main\n";
    let (ok, out, err) = mirror(&[("sources.list", list)]);
    assert!(ok, "{err}");
    assert_eq!(out, "http://plain.example/debian\t\n");
}
