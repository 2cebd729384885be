//! `robust-servo render`: the app's frames written headless as PNG, for handouts and slides.
//! The same code draws them as in the window (egui + our wgpu renderers), on an offscreen wgpu
//! device; where no GPU adapter exists (not even a software one) it fails with exit code 2.
//! The controller plane (`--view region`, `--tab plane`) is drawn with its region computed
//! first (the window's job, run to its end). `--controller pd|pi|pid` sets the design point as
//! a point dragged in the controller plane does (the session's free design); every view then
//! follows it.

use super::{CliError, DesignArgs, FamilyArg, write_out};
use clap::ValueEnum;
use robust_servo_app::headless::{self, LessonFile, LessonStep, RenderRequest};
use robust_servo_app::session::{Design, FreeController, Session, ThemeChoice, View};
use std::path::PathBuf;

/// Which frame to render.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RenderView {
    /// The whole app window (design panel, Nyquist plane, curves, steps).
    App,
    Nyquist,
    Curves,
    Steps,
    /// The controller plane with the region of robust controllers (the PD plane of the IMC-PD
    /// at --lambda, or the plane of --controller): the nominal, box (CDT) and disk test's
    /// regions, the IMC-PD line.
    Region,
}

/// The view the whole app shows (`--view app`), as its view menu sets it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RenderTab {
    Overview,
    Nyquist,
    Curves,
    Steps,
    Family,
    /// The controller plane (the design point, the IMC-PD line and its lambda ticks).
    Plane,
}

/// The theme of the frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RenderTheme {
    Light,
    Dark,
    Projector,
}

/// Largest accepted frame side, pixels.
const MAX_SIDE_PX: u32 = 8192;

/// `--width` and `--height`: 16 ..= [`MAX_SIDE_PX`] pixels.
fn parse_side(text: &str) -> Result<u32, String> {
    let v: u64 = text
        .parse()
        .map_err(|_| format!("`{text}` is not a whole number of pixels"))?;
    if (16..=u64::from(MAX_SIDE_PX)).contains(&v) {
        Ok(v as u32)
    } else {
        Err(format!("{v} must be within 16 .. {MAX_SIDE_PX} pixels"))
    }
}

/// The options of `render`.
#[derive(Debug, Clone, clap::Args)]
pub struct RenderArgs {
    #[command(flatten)]
    pub family: FamilyArg,
    /// Output PNG file.
    #[arg(long, value_name = "FILE.png")]
    pub out: PathBuf,
    // The design point: the IMC-PD of --lambda, or a PD, PI or PID as a point dragged in the
    // controller plane sets it.
    #[command(flatten)]
    pub design: DesignArgs<true>,
    /// Frequency w of the Nyquist view, rad/s (0.1 .. 300).
    #[arg(long, default_value_t = 5.0, allow_hyphen_values = true)]
    pub omega: f64,
    #[arg(long, value_enum, default_value_t = RenderView::App)]
    pub view: RenderView,
    /// Frame width, pixels (16 ..= 8192).
    #[arg(long, allow_hyphen_values = true, default_value_t = 1280, value_parser = parse_side)]
    pub width: u32,
    /// Frame height, pixels (16 ..= 8192).
    #[arg(long, allow_hyphen_values = true, default_value_t = 800, value_parser = parse_side)]
    pub height: u32,
    #[arg(long, value_enum, default_value_t = RenderTheme::Light)]
    pub theme: RenderTheme,
    /// With `--view app`: the view the app shows beside its design panel.
    #[arg(long, value_enum, default_value_t = RenderTab::Overview)]
    pub tab: RenderTab,
    /// Presentation mode (the projector's scale, as the P key sets it).
    #[arg(long)]
    pub presentation: bool,
    /// A lesson step (its id or 1-based number) to draw, with its state, highlights and the
    /// lesson panel (a handout); --lambda, --omega and --view are then the step's.
    #[arg(long, value_name = "STEP", conflicts_with = "controller")]
    pub lesson: Option<String>,
    /// The lesson file the step is in (default: the built-in lesson of the paper).
    #[arg(long, value_name = "FILE.json", requires = "lesson")]
    pub lessons: Option<PathBuf>,
}

pub fn render(req: &RenderArgs, out: &mut dyn std::io::Write) -> Result<(), CliError> {
    let family = robust_servo_core::model::load_family(req.family.family.as_ref())?;
    let design = match req
        .design
        .controller
        .resolve_for(&family.uncertain_plant())?
    {
        Some(c) => Design::Free(FreeController::of(&c)),
        None => Design::ImcPd,
    };
    let session = Session {
        family,
        lambda_s: req.design.lambda()?,
        design,
        omega_rad_s: req.omega,
        theme: match req.theme {
            RenderTheme::Light => ThemeChoice::Light,
            RenderTheme::Dark => ThemeChoice::Dark,
            RenderTheme::Projector => ThemeChoice::Projector,
        },
        view: match req.tab {
            RenderTab::Overview => View::Overview,
            RenderTab::Nyquist => View::Nyquist,
            RenderTab::Curves => View::Curves,
            RenderTab::Steps => View::Steps,
            RenderTab::Family => View::Family,
            RenderTab::Plane => View::Plane,
        },
        options: robust_servo_app::session::ViewOptions {
            presentation: req.presentation,
            ..Default::default()
        },
        ..Session::default()
    };
    let lesson_step = match &req.lesson {
        None => None,
        Some(step) => Some(LessonStep {
            step: step.clone(),
            file: match &req.lessons {
                None => None,
                Some(path) => {
                    let (text, name) = robust_servo_core::lesson::read_lesson_file(path)?;
                    Some(LessonFile { text, name })
                }
            },
        }),
    };
    let view = match req.view {
        RenderView::App => None,
        RenderView::Nyquist => Some(View::Nyquist),
        RenderView::Curves => Some(View::Curves),
        RenderView::Steps => Some(View::Steps),
        RenderView::Region => Some(View::Plane),
    };
    let frame = headless::render(&RenderRequest {
        session,
        lesson_step,
        view,
        width_px: req.width,
        height_px: req.height,
    })?;
    std::fs::write(&req.out, &frame.png).map_err(|source| CliError::Io {
        path: req.out.clone(),
        source,
    })?;
    write_out(
        out,
        &format!(
            "wrote {} ({}x{}, {})\n",
            req.out.display(),
            frame.width_px,
            frame.height_px,
            frame.adapter
        ),
    )
}
