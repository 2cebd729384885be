//! Share links in the page: the URL fragment ([`crate::share`]) read at start and on each
//! `hashchange` (a link pasted into the same tab), for the shell to apply on its next frame as
//! one edit. The shell's own writes of the fragment ([`super::persistence`]) are told apart
//! from the user's by [`note_own_fragment`].

use crate::share::{self, ShareState};
use eframe::egui;
use std::cell::RefCell;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;

#[derive(Default)]
struct LinkState {
    /// A decoded link waiting for the next frame (Err: why it does not decode).
    pending: Option<Result<ShareState, String>>,
    /// The fragment last written by the shell or read from the page (without `#`).
    own_fragment: String,
    /// The app's context, to ask for a frame when a link arrives.
    ctx: Option<egui::Context>,
}

thread_local! {
    static LINK: RefCell<LinkState> = RefCell::new(LinkState::default());
}

/// Reads the page's fragment (applied before the first frame) and listens for changes.
pub fn start(window: &web_sys::Window) -> Result<(), JsValue> {
    let fragment = window.location().hash().unwrap_or_default();
    receive(&fragment);
    let on_change = Closure::<dyn FnMut()>::new(|| {
        let fragment = web_sys::window()
            .and_then(|w| w.location().hash().ok())
            .unwrap_or_default();
        let bare = fragment.strip_prefix('#').unwrap_or(&fragment).to_string();
        let ours = LINK.with_borrow(|l| l.own_fragment == bare);
        if ours {
            return;
        }
        note_own_fragment(&bare);
        receive(&fragment);
        if let Some(ctx) = LINK.with_borrow(|l| l.ctx.clone()) {
            ctx.request_repaint();
        }
    });
    window.add_event_listener_with_callback("hashchange", on_change.as_ref().unchecked_ref())?;
    // The listener lives as long as the page.
    on_change.forget();
    Ok(())
}

fn receive(fragment: &str) {
    let decoded = share::decode_fragment(fragment);
    LINK.with_borrow_mut(|l| {
        l.pending = match decoded {
            Ok(Some(state)) => Some(Ok(state)),
            Ok(None) => None,
            Err(message) => Some(Err(message)),
        }
    });
}

/// The context to wake when a link arrives.
pub fn set_context(ctx: &egui::Context) {
    LINK.with_borrow_mut(|l| l.ctx = Some(ctx.clone()));
}

/// The link that arrived since the last frame, if any: its state, or why it does not decode.
pub fn take() -> Option<Result<ShareState, String>> {
    LINK.with_borrow_mut(|l| l.pending.take())
}

/// The shell wrote this fragment itself (its `hashchange` is not a new link).
pub fn note_own_fragment(fragment: &str) {
    LINK.with_borrow_mut(|l| l.own_fragment = fragment.to_string());
}

/// The fragment last written or read.
pub fn own_fragment() -> String {
    LINK.with_borrow(|l| l.own_fragment.clone())
}

/// The page's address without its fragment: what share links start with.
pub fn base_url() -> Option<String> {
    let location = web_sys::window()?.location();
    let (origin, path, query) = (
        location.origin().ok()?,
        location.pathname().ok()?,
        location.search().ok()?,
    );
    Some(format!("{origin}{path}{query}"))
}
