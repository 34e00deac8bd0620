//! The web page's side of the shell (wasm32 only): the `<canvas>`, the page's state written on it
//! for tests and tools (`data-ready`, `data-frames`, `data-step`, `data-backend`, `data-error`),
//! the file picker, downloads, and starting the app.

use wasm_bindgen::JsCast;

use super::{App, UserEvent};
use crate::options::ViewOptions;
use crate::state::AppState;

/// The page around the app.
pub struct Page {
    canvas: Option<web_sys::HtmlCanvasElement>,
    frames: u64,
}

impl Page {
    pub fn new(canvas_id: &str) -> Self {
        let canvas = web_sys::window()
            .and_then(|w| w.document())
            .and_then(|d| d.get_element_by_id(canvas_id))
            .and_then(|e| e.dyn_into::<web_sys::HtmlCanvasElement>().ok());
        Self { canvas, frames: 0 }
    }

    pub fn canvas(&self) -> Option<web_sys::HtmlCanvasElement> {
        self.canvas.clone()
    }

    /// Sets an attribute on the canvas.
    pub fn set(&self, name: &str, value: &str) {
        if let Some(c) = &self.canvas {
            let _ = c.set_attribute(name, value);
        }
    }

    /// Writes the state on the canvas after a frame.
    pub fn report(&mut self, state: &AppState, ready: bool) {
        self.frames += 1;
        self.set("data-frames", &self.frames.to_string());
        self.set("data-ready", if ready { "1" } else { "0" });
        self.set("data-step", &state.timeline.step.to_string());
        self.set("data-error", state.error.as_deref().unwrap_or(""));
    }

    /// Opens the page's file picker (TODO: the web shell).
    pub fn pick_file(&self) {}

    /// Offers `bytes` as a download named `name` (TODO: the web shell).
    pub fn download(&self, _name: &str, _bytes: &[u8]) {}
}

/// A handle on the running app for the page's scripts: open dropped files.
pub struct WebHandle {
    proxy: winit::event_loop::EventLoopProxy<UserEvent>,
}

impl WebHandle {
    pub fn open(&self, name: String, bytes: Vec<u8>) {
        let _ = self
            .proxy
            .send_event(UserEvent::Open(crate::options::NamedBytes { name, bytes }));
    }
}

/// Starts the app on the page's canvas; returns at once (the browser drives the event loop).
pub fn start_web(options: ViewOptions) -> Result<WebHandle, crate::AppError> {
    use winit::platform::web::EventLoopExtWebSys;
    let event_loop = winit::event_loop::EventLoop::<UserEvent>::with_user_event()
        .build()
        .map_err(|e| crate::AppError::Gpu(format!("cannot start the page's event loop: {e}")))?;
    let proxy = event_loop.create_proxy();
    let app = App::new(options, proxy.clone());
    event_loop.spawn_app(app);
    Ok(WebHandle { proxy })
}
