//! The window example starts and renders frames under a virtual X server (Xvfb). Skips with a
//! loud message where Xvfb is not installed, and fails then under LEANSSS_REQUIRE_GPU=1 (CI
//! installs it).

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn example_binary() -> std::path::PathBuf {
    // target/<profile>/deps/window-<hash> -> target/<profile>/examples/window
    let exe = std::env::current_exe().unwrap();
    exe.parent()
        .unwrap()
        .parent()
        .unwrap()
        .join("examples")
        .join("window")
}

#[test]
fn window_example_renders_frames_under_xvfb() {
    let required = std::env::var("LEANSSS_REQUIRE_GPU").is_ok_and(|v| v == "1");
    if Command::new("Xvfb")
        .arg("-help")
        .stderr(Stdio::null())
        .stdout(Stdio::null())
        .status()
        .is_err()
    {
        assert!(!required, "Xvfb is required here (apt-get install xvfb)");
        eprintln!("\n*** SKIPPED: Xvfb not installed: window example not run ***\n");
        return;
    }
    let bin = example_binary();
    assert!(
        bin.is_file(),
        "{} not built (cargo test builds examples)",
        bin.display()
    );
    let display = format!(":{}", 90 + std::process::id() % 100);
    let mut xvfb = Command::new("Xvfb")
        .args([
            display.as_str(),
            "-screen",
            "0",
            "1280x1024x24",
            "-nolisten",
            "tcp",
        ])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(800));
    let mut child = Command::new(&bin)
        .args([
            "--frames",
            "3",
            "--size",
            "320x240",
            "--distance",
            "4",
            "--background",
            "0,1,0",
            "--drift",
            "2",
        ])
        .env("DISPLAY", &display)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(240);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = xvfb.kill();
            panic!("window example did not finish");
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let mut err = String::new();
    use std::io::Read;
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    let _ = xvfb.kill();
    let _ = xvfb.wait();
    if err.contains("GPU adapter") && !required {
        eprintln!("\n*** SKIPPED: no GPU adapter for the window: {err} ***\n");
        return;
    }
    assert!(status.success(), "window example failed: {err}");
    assert!(err.contains("rendered 3 frames"), "{err}");
}
