//! The `render` command: headless PNG frames of the app and its views, and a clear error
//! (exit code 2) where no GPU adapter exists.

use std::process::Command;

fn robust_servo() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_robust-servo"));
    let xdg = std::env::temp_dir().join("robust_servo_xdg");
    let _ = std::fs::create_dir_all(&xdg);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt as _;
        let _ = std::fs::set_permissions(&xdg, std::fs::Permissions::from_mode(0o700));
    }
    c.env("XDG_RUNTIME_DIR", xdg);
    c
}

fn png_size(path: &std::path::Path) -> (u32, u32) {
    let bytes = std::fs::read(path).expect("the PNG was written");
    assert_eq!(&bytes[1..4], b"PNG");
    let be = |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
    (be(16), be(20))
}

#[test]
fn renders_each_view_to_png() {
    let dir = std::env::temp_dir().join(format!("robust_servo_render_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (view, w, h, extra) in [
        ("app", 1280, 800, vec![]),
        (
            "nyquist",
            640,
            480,
            vec!["--omega", "120", "--theme", "dark"],
        ),
        ("curves", 700, 400, vec!["--lambda", "0.18"]),
        ("steps", 700, 400, vec![]),
    ] {
        let out = dir.join(format!("{view}.png"));
        let (ws, hs) = (w.to_string(), h.to_string());
        let status = robust_servo()
            .args(["render", "--out", out.to_str().unwrap(), "--view", view])
            .args(["--width", &ws, "--height", &hs])
            .args(extra)
            .output()
            .unwrap();
        assert!(
            status.status.success(),
            "{view}: {}",
            String::from_utf8_lossy(&status.stderr)
        );
        assert_eq!(png_size(&out), (w, h), "{view}");
    }
}

#[test]
fn bad_arguments_and_no_adapter_exit_with_2() {
    let out = std::env::temp_dir().join("robust_servo_never.png");
    for args in [
        vec!["--omega", "1000"],
        vec!["--lambda", "0"],
        vec!["--width", "4"],
    ] {
        let r = robust_servo()
            .args(["render", "--out", out.to_str().unwrap()])
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(r.status.code(), Some(2), "{args:?}");
        assert!(!String::from_utf8_lossy(&r.stderr).trim().is_empty());
    }
    // No backend that exists on this platform: no adapter at all.
    if cfg!(target_os = "linux") {
        let r = robust_servo()
            .env("WGPU_BACKEND", "dx12")
            .args(["render", "--out", out.to_str().unwrap()])
            .output()
            .unwrap();
        assert_eq!(r.status.code(), Some(2));
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(err.contains("no GPU adapter found"), "{err}");
    }
}
