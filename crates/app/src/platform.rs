//! What the shell that runs the app (the native window, the browser page, a test) hands it.
//! The app never reaches into a shell: the browser's page code (crates/app/src/web/) depends on the app,
//! not the other way round.
//!
//! * [`Platform::share_base_url`]: the page's address for share links (the browser shell sets
//!   it; without it, File > Copy share link is not offered).
//! * [`RectSink`]: where the widgets a test aims at were drawn (the lambda slider, the File
//!   menu...). A shell that wants them installs a sink in the egui context
//!   ([`RectSink::install`]); without one [`note_rect`] does nothing.

use eframe::egui;
use std::sync::{Arc, Mutex};

/// The shell's side of the app.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Platform {
    /// The address that a share link's fragment is appended to (origin, path and query of the
    /// page), or None where there is no page.
    pub share_base_url: Option<String>,
}

/// The widget rectangles (egui points) noted during the frames since the last
/// [`RectSink::take`], by name; a name noted again replaces its rectangle.
#[derive(Debug, Clone, Default)]
pub struct RectSink(Arc<Mutex<Vec<(&'static str, egui::Rect)>>>);

impl RectSink {
    fn id() -> egui::Id {
        egui::Id::unique("robust_servo_rect_sink")
    }

    /// A new sink, installed in `ctx`: from now on [`note_rect`] records into it.
    pub fn install(ctx: &egui::Context) -> Self {
        let sink = Self::default();
        ctx.data_mut(|d| d.insert_temp(Self::id(), sink.clone()));
        sink
    }

    /// The rectangles noted so far, which are forgotten (the next frame notes what it draws:
    /// a closed menu's items are gone).
    pub fn take(&self) -> Vec<(&'static str, egui::Rect)> {
        self.0
            .lock()
            .map(|mut v| std::mem::take(&mut *v))
            .unwrap_or_default()
    }

    fn note(&self, name: &'static str, rect: egui::Rect) {
        if let Ok(mut v) = self.0.lock() {
            match v.iter_mut().find(|(n, _)| *n == name) {
                Some(slot) => slot.1 = rect,
                None => v.push((name, rect)),
            }
        }
    }
}

/// Notes where a widget was drawn, for a shell's tests to aim input at it (nothing unless a
/// [`RectSink`] is installed in the context).
pub fn note_rect(name: &'static str, response: &egui::Response) {
    let sink = response
        .ctx
        .data(|d| d.get_temp::<RectSink>(RectSink::id()));
    if let Some(sink) = sink {
        sink.note(name, response.rect);
    }
}

/// Notes a region that is not one widget (a scroll area's viewport, a painted legend), for a
/// shell's tests to check the layout against (nothing unless a [`RectSink`] is installed).
pub fn note_area(ctx: &egui::Context, name: &'static str, rect: egui::Rect) {
    let sink = ctx.data(|d| d.get_temp::<RectSink>(RectSink::id()));
    if let Some(sink) = sink {
        sink.note(name, rect);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rects_are_recorded_only_with_a_sink_and_taken_once() {
        let ctx = egui::Context::default();
        let draw = |ctx: &egui::Context| {
            let mut out = ctx.run_ui(egui::RawInput::default(), |ui| {
                let r = ui.button("a button");
                note_rect("the_button", &r);
            });
            out.textures_delta.clear();
        };
        draw(&ctx);
        let sink = RectSink::install(&ctx);
        assert!(sink.take().is_empty(), "noted before the sink existed");
        draw(&ctx);
        let rects = sink.take();
        assert_eq!(rects.len(), 1);
        assert_eq!(rects[0].0, "the_button");
        assert!(rects[0].1.width() > 0.0 && rects[0].1.height() > 0.0);
        assert!(sink.take().is_empty(), "take forgets");
    }
}
