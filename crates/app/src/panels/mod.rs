//! The panels: each reads [`Session`] and [`Derived`] and emits [`Action`]s; none computes
//! any mathematics (that is [`crate::derived::Derived`]'s job, through the library).

pub mod curves;
pub mod design;
pub mod family;
pub mod ident;
pub mod lesson;
pub mod nyquist;
pub mod plane;
pub mod steps;
pub mod worst;

pub use crate::platform::{note_area, note_rect};
use crate::session::{Design, NyquistBox, Session, ThemeChoice, View, ViewOptions};
use crate::share::ShareState;
use eframe::egui;
use robust_servo_core::analysis::design::RobustnessTest;
use robust_servo_core::lesson::LessonId;
use robust_servo_core::model::Family;

/// What the user asked for, emitted by the panels and applied by the app between frames:
/// an [`Edit`] of the session, or an [`Effect`] on the world outside it.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    Edit(Edit),
    Effect(Effect),
}

/// A change of the [`Session`]: checked whole, applied only when the new session computes
/// (else the state is kept and the error shown).
#[derive(Debug, Clone, PartialEq)]
pub enum Edit {
    /// lambda from the slider or a key step: held to the slider's range.
    SetLambda(f64),
    /// w from the slider or a key step: held to its range.
    SetOmega(f64),
    /// lambda typed (or `Home`): any value the family allows, else refused with the range;
    /// the slider's range widens to it.
    EnterLambda(f64),
    /// w typed (or `Home`): within the family's w range, else refused with the range.
    EnterOmega(f64),
    /// Set lambda just above lambda_min of a test (on its robust side).
    SnapLambda(RobustnessTest),
    /// The controller the views analyse: a free design point (the controller plane's drag)
    /// or the IMC-PD of lambda. Every lambda edit puts the design back on the IMC-PD.
    SetDesign(Design),
    SetFamily(Family),
    SetView(View),
    SetTheme(ThemeChoice),
    SetOptions(ViewOptions),
    SetNyquistBox(Option<NyquistBox>),
    /// A share link's state (family, lambda, w, view), applied as one change.
    ApplyLink(ShareState),
    /// A family CSV's text, as opened (the dialog reads the file; the app parses it).
    OpenFamilyCsv {
        text: String,
        source: String,
    },
    /// A session JSON's text.
    OpenSessionJson {
        text: String,
        source: String,
    },
    ResetSession,
    /// Go to a step of a lesson (0-based), setting its state: start, next, previous, reset.
    GoToLessonStep {
        lesson_id: LessonId,
        step: usize,
    },
    /// A lesson file's text, as opened: checked, then its first step is set.
    OpenLessonJson {
        text: String,
        source: String,
    },
    /// The student's choice in the open step's choice task.
    AnswerTask(robust_servo_core::model::Param),
    /// Leave the lesson (the state stays as it is).
    CloseLesson,
    /// Replace the family by the campaign's members.
    UseCampaignFamily,
    /// Append the identified record's mean plant to the family.
    AddIdentifiedMember,
}

/// Anything else the user asks for: dialogs, exports, the clipboard, background jobs and the
/// app's own messages. None changes the session.
#[derive(Debug, Clone, PartialEq)]
pub enum Effect {
    /// Ask for a file and open it (native: rfd dialog; browser: the file picker).
    PickFamilyCsv,
    PickSessionJson,
    PickRecordCsv,
    PickLessonJson,
    SaveSessionJson,
    ExportCurvesCsv,
    ExportViewPng,
    /// Copy the link that restores the current state (where the shell gave a page address).
    CopyShareLink,
    /// A record CSV's text (t,r,u,y), as opened.
    OpenRecordCsv {
        text: String,
        source: String,
    },
    /// Identify the loaded record (worker thread / incremental on the web).
    RunIdentification,
    /// Run the simulated identification campaign.
    RunCampaign,
    /// Find the servo's own lambda limit (a job on request, about 33 ms in a release build).
    FindServoLimit,
    CancelJob,
    DismissError,
    /// Complete a File action with a typed path (the path window, where no dialog opens).
    SubmitPath {
        task: crate::io::PathTask,
        path: String,
    },
    /// Close the path window.
    ClosePathPrompt,
}

/// How much of a view is drawn: all of it, or (a tile of the Overview in presentation mode,
/// where the lesson sets the layers) its caption and plot only.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fit {
    Full,
    Tile,
}

/// The actions a frame's panels emit, in order.
#[derive(Debug, Default)]
pub struct Actions(pub Vec<Action>);

impl Actions {
    pub fn push(&mut self, action: impl Into<Action>) {
        self.0.push(action.into());
    }
}

impl From<Edit> for Action {
    fn from(e: Edit) -> Self {
        Action::Edit(e)
    }
}

impl From<Effect> for Action {
    fn from(e: Effect) -> Self {
        Action::Effect(e)
    }
}

/// The colours of the quantities, shared by the views and the legends.
pub mod palette {
    use eframe::egui::Color32;
    pub const K_EDGE: Color32 = Color32::from_rgb(0xd6, 0x27, 0x28);
    pub const TAU_EDGE: Color32 = Color32::from_rgb(0x2c, 0xa0, 0x2c);
    pub const THETA_EDGE: Color32 = Color32::from_rgb(0x1f, 0x77, 0xb4);
    pub const DISK: Color32 = Color32::from_rgb(0xff, 0x7f, 0x0e);
    pub const CRITICAL: Color32 = Color32::from_rgb(0x94, 0x67, 0xbd);
    pub const CPR: Color32 = Color32::from_rgb(0xe3, 0x77, 0xc2);
    /// The worst member of the box (its point, curve and step response).
    pub const WORST: Color32 = Color32::from_rgb(0xbc, 0xbd, 0x22);
    /// Family members' points: dark brown on light, pale yellow on dark.
    pub fn member(dark: bool) -> Color32 {
        if dark {
            Color32::from_rgb(0xff, 0xe0, 0x80)
        } else {
            Color32::from_rgb(0x6b, 0x3a, 0x2c)
        }
    }
    /// A lesson step's highlight: a translucent gold halo under what it points at.
    pub const HIGHLIGHT: Color32 = Color32::from_rgba_premultiplied(0x80, 0x64, 0x00, 0x80);
    pub const T0_L: Color32 = DISK;
    pub const K_N: Color32 = CRITICAL;
    pub const L_MULT: Color32 = Color32::from_rgb(0x17, 0xbe, 0xcf);
    pub const T0: Color32 = Color32::from_rgb(0x7f, 0x7f, 0x7f);
    /// The value-set fill (alpha applied by the renderer).
    pub fn fill(dark: bool) -> Color32 {
        if dark {
            Color32::from_rgba_unmultiplied(0x6f, 0xa8, 0xdc, 110)
        } else {
            Color32::from_rgba_unmultiplied(0x4a, 0x80, 0xc8, 110)
        }
    }
    /// The controller plane's region fills, opaque, in drawing order: the nominal plant's
    /// stabilising region, the box's robust region (CDT) over it, the disk test's over that.
    pub fn region(dark: bool) -> [Color32; 3] {
        if dark {
            [
                Color32::from_rgb(0x3a, 0x36, 0x2a),
                Color32::from_rgb(0x2b, 0x55, 0x33),
                Color32::from_rgb(0x27, 0x4f, 0x6c),
            ]
        } else {
            [
                Color32::from_rgb(0xec, 0xe6, 0xd2),
                Color32::from_rgb(0xb5, 0xde, 0xae),
                Color32::from_rgb(0x86, 0xbc, 0xdc),
            ]
        }
    }
    /// The outline of the box's robust region (the exact CDT boundary).
    pub fn region_outline(dark: bool) -> Color32 {
        if dark {
            Color32::from_rgb(0x8f, 0xd6, 0x8a)
        } else {
            Color32::from_rgb(0x1e, 0x6b, 0x1e)
        }
    }
    pub fn ribbon(dark: bool) -> Color32 {
        if dark {
            Color32::from_rgba_unmultiplied(0xb0, 0xb0, 0xb0, 40)
        } else {
            Color32::from_rgba_unmultiplied(0x60, 0x60, 0x60, 32)
        }
    }
}

/// A label with a tooltip.
pub fn label_tip(ui: &mut egui::Ui, text: impl Into<egui::WidgetText>, tip: &str) {
    ui.label(text).on_hover_text(tip);
}

/// Whether the session is in the dark theme.
pub fn is_dark(session: &Session) -> bool {
    session.theme == ThemeChoice::Dark
}

/// Width of a highlight's halo, points (times [`line_scale`]).
pub const HALO_WIDTH: f32 = 9.0;

/// How much thicker lines and markers are drawn: 2 in presentation mode, else 1.
pub fn line_scale(session: &Session) -> f32 {
    if session.options.presentation {
        2.0
    } else {
        1.0
    }
}

/// A lesson highlight's halo under a plot line: the same points, wide, in the highlight's gold,
/// without a legend entry or hover.
pub fn halo_line(plot_ui: &mut egui_plot::PlotUi<'_>, pts: &[[f64; 2]], session: &Session) {
    plot_ui.line(
        egui_plot::Line::new("", egui_plot::PlotPoints::from(pts.to_vec()))
            .color(palette::HIGHLIGHT)
            .width(HALO_WIDTH * line_scale(session))
            .allow_hover(false),
    );
}
