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

/// Runs `render --out OUT --view VIEW --width W --height H EXTRA...`; it must succeed.
fn render_ok(out: &std::path::Path, view: &str, (w, h): (u32, u32), extra: &[&str]) {
    let (ws, hs) = (w.to_string(), h.to_string());
    let r = robust_servo()
        .args(["render", "--out", out.to_str().unwrap(), "--view", view])
        .args(["--width", &ws, "--height", &hs])
        .args(extra)
        .output()
        .unwrap();
    assert!(
        r.status.success(),
        "{view} {extra:?}: {}",
        String::from_utf8_lossy(&r.stderr)
    );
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
        ("region", 800, 600, vec!["--theme", "dark"]),
    ] {
        let out = dir.join(format!("{view}.png"));
        render_ok(&out, view, (w, h), &extra);
        assert_eq!(png_size(&out), (w, h), "{view}");
    }
}

#[test]
fn the_apps_views_and_presentation_mode_render_at_the_asked_pixels() {
    // scripts/screenshots.sh: the whole app with each view, and presentation mode (its 1.35
    // scale) still 1280 x 800 pixels.
    let dir = std::env::temp_dir().join(format!("robust_servo_tabs_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut pictures = Vec::new();
    for extra in [
        vec!["--tab", "overview"],
        vec!["--tab", "family"],
        vec!["--tab", "overview", "--presentation"],
    ] {
        let out = dir.join(format!("{}.png", extra.join("_")));
        render_ok(&out, "app", (1280, 800), &extra);
        assert_eq!(png_size(&out), (1280, 800), "{extra:?}");
        pictures.push(std::fs::read(&out).unwrap());
    }
    assert_ne!(
        pictures[0], pictures[1],
        "the family view is another picture"
    );
    assert_ne!(
        pictures[0], pictures[2],
        "presentation mode is another picture"
    );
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

/// The plot rect of the Nyquist view in a frame: the bounding box of the pixels of exactly
/// the plot's background colour (egui's extreme_bg_color, used nowhere else in the view).
fn plot_rect(img: &image::RgbaImage, bg: [u8; 3]) -> eframe::egui::Rect {
    let (mut x0, mut y0, mut x1, mut y1) = (u32::MAX, u32::MAX, 0, 0);
    for (x, y, p) in img.enumerate_pixels() {
        if p.0[..3] == bg {
            x0 = x0.min(x);
            y0 = y0.min(y);
            x1 = x1.max(x);
            y1 = y1.max(y);
        }
    }
    assert!(x0 < x1 && y0 < y1, "no plot background in the frame");
    eframe::egui::Rect::from_min_max(
        eframe::egui::pos2(x0 as f32, y0 as f32),
        eframe::egui::pos2((x1 + 1) as f32, (y1 + 1) as f32),
    )
}

/// The frame's pixels against the value set: where `ValueSet::contains` says the set is
/// (with a margin of 3 px all round, so that the mapping's rounding cannot matter), the
/// fill's colour blended over the plot background; where it says the set is not, the
/// background. Lines, markers, the legend and labels are drawn over both, so each class
/// must hold for most (not all) of its pixels: an empty or a full frame fails both ways.
#[test]
fn nyquist_frame_shows_the_value_set_where_the_oracle_says() {
    use eframe::egui::pos2;
    use robust_servo_app::derived::Derived;
    use robust_servo_app::panels::nyquist::{ScreenFromNyquist, auto_box};
    use robust_servo_app::session::{Session, ThemeChoice};
    use robust_servo_core::analysis::ValueSet;
    let dir = std::env::temp_dir().join(format!("robust_servo_content_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // (w, theme, background, fill colour unmultiplied + alpha: the app's palette::fill).
    for (omega, dark, bg, fill) in [
        (5.0, false, [255u8, 255, 255], [0x4a_u8, 0x80, 0xc8, 110]),
        (13.0, false, [255, 255, 255], [0x4a, 0x80, 0xc8, 110]),
        (5.0, true, [10, 10, 10], [0x6f, 0xa8, 0xdc, 110]),
        (40.0, true, [10, 10, 10], [0x6f, 0xa8, 0xdc, 110]),
    ] {
        let out = dir.join(format!("nyquist_{omega}_{dark}.png"));
        let w = omega.to_string();
        let mut args = vec!["--omega", w.as_str(), "--width", "640", "--height", "480"];
        if dark {
            args.extend(["--theme", "dark"]);
        }
        let r = robust_servo()
            .args([
                "render",
                "--out",
                out.to_str().unwrap(),
                "--view",
                "nyquist",
            ])
            .args(&args)
            .output()
            .unwrap();
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let img = image::open(&out).unwrap().to_rgba8();
        assert_eq!(img.dimensions(), (640, 480));
        let rect = plot_rect(&img, bg);
        assert!(
            rect.width() > 560.0 && rect.height() > 360.0,
            "w {omega}: the plot rect {rect:?} is too small"
        );
        let session = Session {
            lambda_s: 0.265,
            omega_rad_s: omega,
            theme: if dark {
                ThemeChoice::Dark
            } else {
                ThemeChoice::Light
            },
            ..Session::default()
        };
        let derived = Derived::new(&session).unwrap();
        let map = ScreenFromNyquist {
            rect,
            view: auto_box(&derived, rect),
        };
        let vs = ValueSet::new(&derived.plant, &derived.controller, omega);
        let alpha = f64::from(fill[3]) / 255.0;
        let blended: Vec<f64> = (0..3)
            .map(|i| f64::from(fill[i]) * alpha + f64::from(bg[i]) * (1.0 - alpha))
            .collect();
        let is_fill =
            |p: &image::Rgba<u8>| (0..3).all(|i| (f64::from(p.0[i]) - blended[i]).abs() <= 24.0);
        let is_bg = |p: &image::Rgba<u8>| (0..3).all(|i| p.0[i].abs_diff(bg[i]) <= 4);
        let inside_at = |x: f32, y: f32| vs.contains(map.to_nyquist(pos2(x, y)));
        let (mut inside, mut inside_fill, mut outside, mut outside_bg) = (0, 0, 0, 0);
        let m = 3.0;
        for y in (rect.min.y as u32 + 4..rect.max.y as u32 - 4).step_by(2) {
            for x in (rect.min.x as u32 + 4..rect.max.x as u32 - 4).step_by(2) {
                let (cx, cy) = (x as f32 + 0.5, y as f32 + 0.5);
                let c = inside_at(cx, cy);
                let around = [
                    (-m, 0.0),
                    (m, 0.0),
                    (0.0, -m),
                    (0.0, m),
                    (-m, -m),
                    (m, m),
                    (-m, m),
                    (m, -m),
                ];
                if around
                    .iter()
                    .any(|(dx, dy)| inside_at(cx + dx, cy + dy) != c)
                {
                    continue;
                }
                let p = img.get_pixel(x, y);
                if c {
                    inside += 1;
                    inside_fill += usize::from(is_fill(p));
                } else {
                    outside += 1;
                    outside_bg += usize::from(is_bg(p));
                }
            }
        }
        let f_in = inside_fill as f64 / inside.max(1) as f64;
        let f_out = outside_bg as f64 / outside.max(1) as f64;
        eprintln!(
            "w {omega}: {inside} px inside the set, {:.1} % fill; {outside} px outside, {:.1} % background",
            100.0 * f_in,
            100.0 * f_out
        );
        assert!(
            inside > 500,
            "w {omega}: the set covers {inside} sampled px only"
        );
        assert!(
            outside > 500,
            "w {omega}: {outside} sampled px outside only"
        );
        // Measured 86-89 %: the rest are the edge images, markers and labels drawn over it.
        assert!(
            f_in >= 0.8,
            "w {omega}: only {:.1} % of the set is filled",
            100.0 * f_in
        );
        assert!(
            f_out >= 0.9,
            "w {omega}: only {:.1} % of the rest is background",
            100.0 * f_out
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `render --lesson`: every built-in step draws its own picture for a handout. The frames are
/// compared without the lesson panel (whose text differs anyway): what must differ is the
/// state and the highlights the step sets on the design panel and the view.
#[test]
fn each_builtin_lesson_step_renders_a_different_picture() {
    let lesson = robust_servo_core::lesson::builtin("paper").unwrap();
    let dir = std::env::temp_dir().join(format!("robust_servo_lessons_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (w, h) = (1280u32, 800u32);
    let panel_px = robust_servo_app::panels::lesson::LESSON_PANEL_WIDTH as u32 + 16;
    let mut frames: Vec<(String, Vec<u8>)> = Vec::new();
    for (i, step) in lesson.steps.iter().enumerate() {
        let path = dir.join(format!("{}.png", step.id));
        let number = (i + 1).to_string();
        // By number for odd steps, by id for even ones: both name a step.
        let which = if i % 2 == 0 {
            number.as_str()
        } else {
            step.id.as_str()
        };
        let out = robust_servo()
            .args(["render", "--lesson", which, "--out"])
            .arg(&path)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}: {}",
            step.id,
            String::from_utf8_lossy(&out.stderr)
        );
        let img = image::load_from_memory(&std::fs::read(&path).unwrap())
            .unwrap()
            .to_rgba8();
        assert_eq!((img.width(), img.height()), (w, h));
        let mut kept = Vec::new();
        for y in 0..h {
            for x in 0..w - panel_px {
                kept.extend_from_slice(&img.get_pixel(x, y).0);
            }
        }
        frames.push((step.id.to_string(), kept));
    }
    for (i, (a, fa)) in frames.iter().enumerate() {
        for (b, fb) in &frames[i + 1..] {
            let differing = fa
                .chunks(4)
                .zip(fb.chunks(4))
                .filter(|(p, q)| p != q)
                .count();
            assert!(
                differing > 500,
                "steps {a} and {b} differ in {differing} px only"
            );
        }
    }
    // A step that does not exist: exit 2, naming the steps there are.
    let out = robust_servo()
        .args(["render", "--lesson", "nope", "--out"])
        .arg(dir.join("x.png"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no step 'nope'") && err.contains("rig"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The Nyquist legend never hides -1, L0 or the CPR point where a corner is free of them:
/// over a sweep of w on the paper's family, in the automatic view. At w = 5 the old fixed
/// top-left place covered -1 (the lesson's value-set step showed it under the legend).
#[test]
fn the_nyquist_legend_keeps_clear_of_the_critical_point() {
    use eframe::egui::{Rect, pos2, vec2};
    use num_complex::Complex64;
    use robust_servo_app::derived::Derived;
    use robust_servo_app::panels::nyquist::{
        LEGEND_SIZE, ScreenFromNyquist, auto_box, legend_rect,
    };
    use robust_servo_app::session::Session;
    let size = LEGEND_SIZE;
    let mut moved = 0;
    for i in 0..40 {
        let omega = 0.5 * 100f64.powf(i as f64 / 39.0);
        let session = Session {
            lambda_s: 0.265,
            omega_rad_s: omega,
            ..Session::default()
        };
        let derived = Derived::new(&session).unwrap();
        let rect = Rect::from_min_size(pos2(0.0, 0.0), vec2(640.0, 480.0));
        let map = ScreenFromNyquist {
            rect,
            view: auto_box(&derived, rect),
        };
        let a = &derived.at_omega;
        let marks = [
            map.to_screen(Complex64::new(-1.0, 0.0)),
            map.to_screen(a.value_set.l0),
            map.to_screen(a.cpr.point),
        ];
        let (bbox_min, bbox_max) = derived.at_omega_bbox;
        let set_box = Rect::from_two_pos(map.to_screen(bbox_min), map.to_screen(bbox_max));
        let at = legend_rect(rect, size, &marks, set_box);
        assert!(rect.contains_rect(at), "w {omega}: {at:?} outside the plot");
        let top_left = Rect::from_min_size(pos2(8.0, 8.0), size);
        let free = [
            top_left,
            Rect::from_min_size(pos2(640.0 - 8.0 - size.x, 8.0), size),
            Rect::from_min_size(pos2(8.0, 480.0 - 8.0 - size.y), size),
        ]
        .iter()
        .any(|r| !marks.iter().any(|p| r.contains(*p)));
        if free {
            for p in marks {
                assert!(!at.contains(p), "w {omega}: the legend {at:?} covers {p:?}");
            }
        }
        if at != top_left {
            moved += 1;
        }
        if (omega - 5.0).abs() < 0.6 {
            // Near w = 5 -1 sits in the top-left corner of the automatic view.
            assert!(top_left.contains(marks[0]) && at != top_left, "w {omega}");
        }
    }
    assert!(moved > 0);
}

/// `render --controller`: the design point set to a free controller. The IMC-PD of lambda
/// written as a PD draws the `--lambda` frame (within the snapshots' pixel budget, kittest.toml;
/// below the curves view's title, which names the design); a lambda other than the default, so
/// that a render ignoring `--controller` (the default lambda's frame) fails. Another PD draws
/// another picture. Bad combinations exit 2 before drawing.
#[test]
fn render_draws_a_free_controller_as_the_design_point() {
    use egui_kittest::{SnapshotOptions, try_image_snapshot_options};
    let dir = std::env::temp_dir().join(format!("robust_servo_free_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let nominal = robust_servo_core::model::Family::table2().nominal();
    let pd = crate::cli_support::imc_as_pd_args(nominal.k(), nominal.tau(), 0.2);
    let pd: Vec<&str> = pd.iter().map(String::as_str).collect();
    // Rows of the frame compared: the curves view's below its title row.
    let below_title = |view: &str| if view == "curves" { 32 } else { 0 };
    let render = |name: &str, view: &str, design: &[&str]| {
        let out = dir.join(format!("{name}.png"));
        render_ok(&out, view, (640, 400), design);
        let img = image::open(&out).unwrap().to_rgba8();
        let top = below_title(view);
        let kept = image::imageops::crop_imm(&img, 0, top, img.width(), img.height() - top);
        let kept = kept.to_image();
        // The compared rows are what `matches` reads back as `name`.png.
        kept.save(&out).unwrap();
        kept
    };
    // The snapshots' comparison (kittest.toml's threshold and pixel budget) of `img` against
    // the rows `render` saved as `name`.png.
    let options = SnapshotOptions::new().output_path(&dir);
    let matches = |img: &image::RgbaImage, name: &str| {
        try_image_snapshot_options(img, name, &options).is_ok()
    };
    let differing = |a: &image::RgbaImage, b: &image::RgbaImage| {
        a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count()
    };
    // Under UPDATE_SNAPSHOTS kittest saves `img` as the reference instead of comparing.
    let compare = std::env::var_os("UPDATE_SNAPSHOTS").is_none();
    for view in ["curves", "nyquist"].into_iter().filter(|_| compare) {
        let imc = render(&format!("{view}_imc"), view, &["--lambda", "0.2"]);
        let default = render(&format!("{view}_default"), view, &[]);
        assert!(
            !matches(&default, &format!("{view}_imc")),
            "{view}: lambda 0.265 draws lambda 0.2's frame"
        );
        let free = render(&format!("{view}_free"), view, &pd);
        assert!(
            matches(&free, &format!("{view}_imc")),
            "{view}: the IMC-PD as a PD differs from --lambda in {} px",
            differing(&free, &imc)
        );
        let other = render(
            &format!("{view}_other"),
            view,
            &["--controller", "pd", "--kp", "1.6", "--kd", "0.6"],
        );
        let n = differing(&other, &imc);
        eprintln!(
            "{view}: the IMC-PD as a PD differs from --lambda in {} px, another PD in {n} px",
            differing(&free, &imc)
        );
        assert!(
            !matches(&other, &format!("{view}_imc")) && n > 1000,
            "{view}: another PD differs in {n} px only"
        );
    }
    // Every view draws a free PI (the region view: the PI plane's region).
    for view in ["app", "steps", "region"] {
        render(
            &format!("{view}_pi"),
            view,
            &["--controller", "pi", "--kp", "0.5", "--ki", "0.2"],
        );
    }
    let out = dir.join("never.png");
    for (args, needle) in [
        ("--lambda 0.2 --controller pd --kp 1 --kd 0.3", "--lambda"),
        ("--controller pd --kp 1", "--kd"),
        ("--controller pi --kp 1", "--ki"),
        ("--kd 0.3", "--controller"),
        (
            "--controller pd --kp 0 --kd 1",
            "cancels the plant's integrator",
        ),
        ("--controller pd --kp 1 --kd 0.3 --lesson 1", "--lesson"),
    ] {
        let r = robust_servo()
            .args(["render", "--out", out.to_str().unwrap()])
            .args(args.split_whitespace())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(needle) && !err.contains("panicked"),
            "{args:?}: {err}"
        );
        assert!(!out.exists(), "{args:?} wrote a frame");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
