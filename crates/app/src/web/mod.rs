//! The browser shell (wasm32 only): runs the app on the page's canvas (web/index.html) and
//! connects it to the page. The app knows nothing of it: the shell hands the app its
//! [`crate::platform::Platform`] (the page's address for share links) and applies what the
//! page brings as ordinary actions.
//!
//! * here, the boot: [`main`] starts eframe's `WebRunner` on `<canvas id="the_canvas_id">`.
//!   The wgpu backend is WebGPU where the browser has it and WebGL2 otherwise (egui-wgpu's
//!   detection); the query `?renderer=webgl` or `?renderer=webgpu` forces one. A start
//!   failure or a panic is shown in the page's `#error` box (and logged to the console). After
//!   the second frame (the first one is painted by then) `<body>` gets `data-app-ready="1"`.
//! * [`persistence`]: the session in local storage and the state in the URL fragment.
//! * [`link`]: share links: the fragment at start and on `hashchange`, applied as one edit.
//! * [`telemetry`]: `window.__robustServo` and the frame log, for the browser tests and
//!   `scripts/bench-web.sh`, only when the page is opened with `?telemetry` in its query.

mod link;
mod persistence;
mod telemetry;

use crate::RobustServoApp;
use crate::panels::Edit;
use crate::platform::Platform;
use eframe::egui;
use eframe::egui_wgpu::wgpu;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;

/// The canvas of web/index.html.
const CANVAS_ID: &str = "the_canvas_id";

/// The wasm entry point (called by `main` in src/main.rs).
pub fn main() {
    // Warnings and errors to the console; eframe and wgpu log a lot at lower levels.
    let _ = eframe::WebLogger::init(log::LevelFilter::Warn);
    // Installs eframe's panic hook (console.error); ours, chained after it, shows the panic.
    let runner = eframe::WebRunner::new();
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        previous(info);
        show_error(&format!("The app stopped with an error (panic): {info}"));
    }));
    wasm_bindgen_futures::spawn_local(async move {
        if let Err(e) = start(&runner).await {
            let message = e
                .as_string()
                .or_else(|| js_sys::JSON::stringify(&e).ok().and_then(|s| s.as_string()))
                .unwrap_or_else(|| format!("{e:?}"));
            log::error!("the app failed to start: {message}");
            show_error(&format!("The app failed to start: {message}"));
        }
    });
}

async fn start(runner: &eframe::WebRunner) -> Result<(), JsValue> {
    let window = web_sys::window().ok_or("no window")?;
    let document = window.document().ok_or("no document")?;
    let canvas = document
        .get_element_by_id(CANVAS_ID)
        .ok_or_else(|| format!("no element with id {CANVAS_ID}"))?
        .dyn_into::<web_sys::HtmlCanvasElement>()
        .map_err(|_| format!("#{CANVAS_ID} is not a canvas"))?;

    let mut options = eframe::WebOptions::default();
    let query = window.location().search().unwrap_or_default();
    let forced = if query.contains("renderer=webgl") {
        Some(wgpu::Backends::GL)
    } else if query.contains("renderer=webgpu") {
        Some(wgpu::Backends::BROWSER_WEBGPU)
    } else {
        None
    };
    if let Some(backends) = forced
        && let eframe::egui_wgpu::WgpuSetup::CreateNew(create_new) =
            &mut options.wgpu_options.wgpu_setup
    {
        create_new.instance_descriptor.backends = backends;
    }
    let telemetry_on = telemetry::requested(&query);

    link::start(&window)?;
    runner
        .start(
            canvas,
            options,
            Box::new(move |cc| {
                let backend = match cc.wgpu_render_state.as_ref() {
                    Some(rs) => match rs.adapter.get_info().backend {
                        wgpu::Backend::BrowserWebGpu => "WebGPU".to_string(),
                        wgpu::Backend::Gl => "WebGL2".to_string(),
                        other => format!("{other:?}"),
                    },
                    None => "none".to_string(),
                };
                link::set_context(&cc.egui_ctx);
                Ok(Box::new(WebApp::new(cc, telemetry_on.then_some(backend))))
            }),
        )
        .await?;
    hide_element("loading");
    Ok(())
}

/// The app the page runs: the app itself, each frame wrapped in the shell's work.
struct WebApp {
    app: RobustServoApp,
    saver: persistence::Saver,
    telemetry: Option<telemetry::Telemetry>,
    frame: u64,
    /// The page's notice banner (an unreadable stored session, a malformed link).
    notice: Option<String>,
}

impl WebApp {
    /// `telemetry_backend`: the wgpu backend's name where telemetry was asked for.
    fn new(cc: &eframe::CreationContext<'_>, telemetry_backend: Option<String>) -> Self {
        let (session, saver, notice) = persistence::load();
        let mut app = RobustServoApp::with_creation_context(cc, session);
        app.platform = Platform {
            share_base_url: link::base_url(),
        };
        let telemetry = telemetry_backend.map(|b| telemetry::Telemetry::install(&cc.egui_ctx, b));
        show_notice(notice.as_deref());
        Self {
            app,
            saver,
            telemetry,
            frame: 0,
            notice,
        }
    }
}

impl eframe::App for WebApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let start_ms = now_ms();
        if let Some(taken) = link::take() {
            match taken {
                Ok(state) => {
                    if self.notice.take().is_some() {
                        show_notice(None);
                    }
                    self.app.apply(Edit::ApplyLink(state));
                }
                Err(message) => {
                    self.notice = Some(format!(
                        "This link could not be read ({message}); showing the default state instead."
                    ));
                    show_notice(self.notice.as_deref());
                    self.app.apply(Edit::ApplyLink(Default::default()));
                }
            }
        }
        let recomputed_before = self.app.recompute_count();
        self.app.ui(ui, frame);
        let ui_ms = now_ms() - start_ms;
        self.saver.end_frame(ui.ctx(), &self.app);
        self.frame += 1;
        if let Some(t) = self.telemetry.as_mut() {
            let recompute_ms = (self.app.recompute_count() != recomputed_before)
                .then_some(self.app.derived.timing.ms)
                .flatten();
            let times = telemetry::FrameTimes {
                ui_ms,
                previous_frame_ms: frame.info().cpu_usage.map(|s| f64::from(s) * 1e3),
                recompute_ms,
            };
            t.end_frame(
                ui.ctx(),
                &self.app,
                self.frame,
                times,
                self.notice.as_deref(),
            );
        }
        match self.frame {
            // Make sure a second frame comes, after which the page is marked ready.
            1 => ui.ctx().request_repaint(),
            2 => {
                if let Some(body) = web_sys::window()
                    .and_then(|w| w.document())
                    .and_then(|d| d.body())
                {
                    let _ = body.dataset().set("appReady", "1");
                }
            }
            _ => {}
        }
    }
}

/// `performance.now()`, ms (0 where there is none).
fn now_ms() -> f64 {
    web_sys::window()
        .and_then(|w| w.performance())
        .map_or(0.0, |p| p.now())
}

fn element(id: &str) -> Option<web_sys::HtmlElement> {
    web_sys::window()?
        .document()?
        .get_element_by_id(id)?
        .dyn_into::<web_sys::HtmlElement>()
        .ok()
}

fn hide_element(id: &str) {
    if let Some(e) = element(id) {
        e.set_hidden(true);
    }
}

/// Shows the page's error box (and hides the loading indicator); `<body>` gets
/// `data-app-error="1"`.
fn show_error(message: &str) {
    hide_element("loading");
    if let Some(e) = element("error") {
        let text = element("error_text").unwrap_or_else(|| e.clone());
        text.set_text_content(Some(message));
        e.set_hidden(false);
    }
    if let Some(body) = web_sys::window()
        .and_then(|w| w.document())
        .and_then(|d| d.body())
    {
        let _ = body.dataset().set("appError", "1");
    }
}

/// Shows (Some) or hides (None) the page's notice banner.
fn show_notice(message: Option<&str>) {
    if let Some(e) = element("notice") {
        if let Some(text) = element("notice_text") {
            text.set_text_content(message);
        }
        e.set_hidden(message.is_none());
    }
}
