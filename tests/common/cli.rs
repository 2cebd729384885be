//! Running the `robust-servo` binary from a test, and the files its tests hand it (only in the
//! binaries of the `robust-servo` package, which Cargo builds the binary for).
#![allow(dead_code)]

/// Runs the binary: (exit code, stdout, stderr).
pub fn run_cli(args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_robust-servo"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Writes `text` to a file `name` in this test process's own temporary directory (`tag`
/// names the test file) and returns its path.
pub fn temp_file(tag: &str, name: &str, text: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("robust-servo-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// The IMC-PD of `lambda` on the nominal (`k0`, `tau0`) as `--controller pd` arguments:
/// Kp = 1/(lambda K0), Kd = tau0/(lambda K0) (Eqs. 18-20), each in Rust's shortest round-trip
/// form.
pub fn imc_as_pd_args(k0: f64, tau0: f64, lambda: f64) -> Vec<String> {
    let kp = format!("{:e}", 1.0 / (lambda * k0));
    let kd = format!("{:e}", tau0 / (lambda * k0));
    ["--controller", "pd", "--kp", &kp, "--kd", &kd]
        .map(String::from)
        .to_vec()
}
