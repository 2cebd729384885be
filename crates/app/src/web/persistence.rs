//! The session in the page: in local storage under [`SESSION_KEY`] (the JSON of Save
//! session; eframe's own persistence, ron, is left out of the browser build to keep the .wasm
//! small), and its share-link subset in the URL fragment (`history.replaceState`). Read before
//! the first frame (unreadable: the defaults and a notice); written when the session changed,
//! at most every [`WRITE_INTERVAL_MS`]. A frame where the session did not change costs
//! nothing: the app's session generation is compared, not the session's JSON.

use super::link;
use crate::session::Session;
use crate::share::{self, ShareState};
use crate::{RobustServoApp, SESSION_KEY};
use eframe::egui;
use wasm_bindgen::prelude::*;

/// Least time between two writes of the URL fragment and of local storage, ms (browsers
/// throttle history updates).
pub const WRITE_INTERVAL_MS: f64 = 300.0;

/// What was last written, and when.
pub struct Saver {
    /// The session generation last written (None: nothing yet, write on the first frame).
    generation: Option<u64>,
    /// The session JSON last written to (or read from) local storage.
    json: String,
    last_write_ms: f64,
}

/// The stored session (or the defaults, with the notice to show when it was unreadable).
pub fn load() -> (Session, Saver, Option<String>) {
    let saver = |json: String| Saver {
        generation: None,
        json,
        last_write_ms: f64::NEG_INFINITY,
    };
    match read_stored() {
        Some(Ok((session, json))) => (session, saver(json), None),
        // Kept in local storage until the user changes something (then overwritten).
        Some(Err(message)) => (
            Session::default(),
            saver(String::new()),
            Some(format!(
                "The session saved in this browser could not be read ({message}); showing the default state instead."
            )),
        ),
        None => (Session::default(), saver(String::new()), None),
    }
}

fn read_stored() -> Option<Result<(Session, String), String>> {
    let storage = web_sys::window()?.local_storage().ok()??;
    let json = storage.get_item(SESSION_KEY).ok()??;
    Some(
        Session::from_json(&json, "local storage")
            .map(|s| (s, json))
            .map_err(|e| e.to_string()),
    )
}

impl Saver {
    /// After the app's frame: writes the fragment and local storage if the session changed
    /// (or asks for a frame once the interval has passed).
    pub fn end_frame(&mut self, ctx: &egui::Context, app: &RobustServoApp) {
        let generation = app.session_generation();
        if self.generation == Some(generation) {
            return;
        }
        let now = super::now_ms();
        if now - self.last_write_ms < WRITE_INTERVAL_MS {
            // Write it once the interval has passed, even if nothing else repaints.
            ctx.request_repaint_after(std::time::Duration::from_millis(WRITE_INTERVAL_MS as u64));
            return;
        }
        self.generation = Some(generation);
        self.last_write_ms = now;
        let Some(window) = web_sys::window() else {
            return;
        };
        let fragment = share::encode(&ShareState::from_session(&app.session));
        if fragment != link::own_fragment() {
            link::note_own_fragment(&fragment);
            if let Ok(history) = window.history() {
                let _ = history.replace_state_with_url(
                    &JsValue::NULL,
                    "",
                    Some(&format!("#{fragment}")),
                );
            }
        }
        let json = serde_json::to_string(&app.session).unwrap_or_default();
        if json != self.json {
            if let Ok(Some(storage)) = window.local_storage()
                && storage.set_item(SESSION_KEY, &json).is_err()
            {
                log::warn!("the session could not be saved in local storage (full or disabled)");
            }
            self.json = json;
        }
    }
}
