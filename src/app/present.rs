//! Presenter mode (`pfclab gui --present`, F5, or the checkbox in the lesson bar): readable
//! from the back of a lecture hall: text and widgets zoomed by [`PRESENT_ZOOM`], a
//! high-contrast dark theme (pure black background, white text, thicker strokes), and only
//! the open lesson's few views ([`super::lessons::Lesson::present_views`]), drawn large.
//! Also the lesson views' layout and "save views as PNG" (an egui screenshot of the window).

use super::lessons::View;
use super::App;
use egui::{Color32, Stroke, Ui, Visuals};
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

/// Zoom factor of presenter mode (1.0 = normal).
pub const PRESENT_ZOOM: f32 = 1.6;

/// The high-contrast visuals of presenter mode.
pub(crate) fn present_visuals() -> Visuals {
    let mut v = Visuals::dark();
    v.override_text_color = Some(Color32::WHITE);
    v.panel_fill = Color32::BLACK;
    v.window_fill = Color32::BLACK;
    v.extreme_bg_color = Color32::BLACK;
    v.faint_bg_color = Color32::from_gray(30);
    v.widgets.noninteractive.bg_stroke = Stroke::new(1.5, Color32::from_gray(200));
    v.widgets.noninteractive.fg_stroke = Stroke::new(1.5, Color32::WHITE);
    v.widgets.inactive.fg_stroke = Stroke::new(2.0, Color32::WHITE);
    v.widgets.hovered.fg_stroke = Stroke::new(2.5, Color32::YELLOW);
    v.widgets.active.fg_stroke = Stroke::new(2.5, Color32::YELLOW);
    v.selection.bg_fill = Color32::from_rgb(0, 90, 200);
    v.selection.stroke = Stroke::new(2.0, Color32::WHITE);
    v
}

/// How lines and shapes are drawn: with egui's anti-aliasing (feathered edges, more than
/// twice the triangles) or without. A software OpenGL (Mesa's llvmpipe, a lecture-hall PC
/// without a driver) rasterizes every triangle on the CPU, beside the workers, so there the
/// window draws without it (`pfclab bench --gui --antialias on|off` counts the triangles of
/// each, column `tris`). Text is smoothed either way (it comes from the font texture).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Paint {
    /// Anti-aliased lines and shapes.
    pub antialias: bool,
    /// The OpenGL renderer's name, when the window has one (`GL_RENDERER`).
    pub renderer: Option<String>,
}

/// The OpenGL renderer rasterizes on the CPU (by its `GL_RENDERER` name: Mesa's llvmpipe,
/// softpipe and swrast, SwiftShader, Apple's software renderer, Windows' GDI and basic
/// render drivers).
pub fn software_renderer(name: &str) -> bool {
    let n = name.to_ascii_lowercase();
    [
        "llvmpipe",
        "softpipe",
        "swrast",
        "swiftshader",
        "software rasterizer",
        "software renderer",
        "gdi generic",
        "basic render",
    ]
    .iter()
    .any(|s| n.contains(s))
}

impl Default for Paint {
    fn default() -> Self {
        Self::new()
    }
}

impl Paint {
    /// Anti-aliasing on (headless, or before a window says what renders it).
    pub fn new() -> Self {
        Paint { antialias: true, renderer: None }
    }

    /// The window's renderer is `renderer`: anti-aliasing as `forced` says, or else on unless
    /// the renderer is a software one.
    pub fn for_renderer(renderer: Option<String>, forced: Option<bool>) -> Self {
        let soft = renderer.as_deref().is_some_and(software_renderer);
        Paint { antialias: forced.unwrap_or(!soft), renderer }
    }

    /// Whether the renderer is known to be a software one.
    pub fn software(&self) -> bool {
        self.renderer.as_deref().is_some_and(software_renderer)
    }

    /// Makes egui tessellate as set (a change of the option only when it differs).
    pub fn apply(&self, ctx: &egui::Context) {
        if ctx.tessellation_options(|o| o.feathering) != self.antialias {
            ctx.tessellation_options_mut(|o| o.feathering = self.antialias);
        }
    }
}

/// Where screenshots of the window go: `DIR/pfclab-<scenario>-<k>.png`.
#[derive(Debug, Clone, Default)]
pub struct Shots {
    /// Folder (default: the current one).
    pub dir: PathBuf,
    /// Shots taken so far.
    pub count: usize,
    /// Result of the last one, filled in by the screenshot callback.
    pub last: ShotResult,
}

/// Writes an egui screenshot as PNG, atomically ([`crate::fsio::write_atomic`]): `path` is
/// either the complete picture or untouched.
pub(crate) fn save_png(img: &egui::ColorImage, path: &std::path::Path) -> std::result::Result<(), String> {
    let [w, h] = img.size;
    let bytes: Vec<u8> = img.pixels.iter().flat_map(|c| c.to_array()).collect();
    let mut png = Vec::new();
    image::ImageEncoder::write_image(
        image::codecs::png::PngEncoder::new(&mut png),
        &bytes,
        w as u32,
        h as u32,
        image::ExtendedColorType::Rgba8,
    )
    .map_err(|e| format!("{}: {e}", path.display()))?;
    crate::fsio::write_atomic(path, &png, "the screenshot").map_err(|e| e.to_string())
}

/// The outcome of a screenshot, filled in by its callback.
pub(crate) type ShotResult = Arc<Mutex<Option<std::result::Result<PathBuf, String>>>>;

/// Asks the window for a screenshot; the callback writes `path`, puts the outcome in `result`
/// and asks for a frame to show it.
fn request_png(ctx: &egui::Context, path: PathBuf, result: ShotResult) {
    let c = ctx.clone();
    ctx.request_screenshot(move |img| {
        let r = save_png(&img, &path).map(|()| path);
        if let Ok(mut l) = result.lock() {
            *l = Some(r);
        }
        c.request_repaint();
    });
}

/// `pfclab gui --screenshot PNG`: wait until every worker has answered the latest request,
/// let the layout settle for a few frames, save the window as PNG, then close the window.
/// Bounded: after [`ExitShot::TIMEOUT`] the window closes with an error instead.
#[derive(Debug)]
pub(crate) struct ExitShot {
    /// Where the PNG goes.
    pub path: PathBuf,
    /// Frames drawn since the app became idle.
    settled_frames: u32,
    /// The picture has been asked for.
    requested: bool,
    /// When waiting began.
    started: std::time::Instant,
    /// The outcome, read by [`super::run`] after the window closed.
    pub result: ShotResult,
}

impl ExitShot {
    /// Frames drawn after the results are in, before the picture (text layout, textures).
    pub(crate) const SETTLE_FRAMES: u32 = 3;
    /// The longest wait for the results.
    pub(crate) const TIMEOUT: std::time::Duration = std::time::Duration::from_secs(600);

    /// Waits for the results, then writes `path`.
    pub fn new(path: PathBuf) -> Self {
        Self {
            path,
            settled_frames: 0,
            requested: false,
            started: std::time::Instant::now(),
            result: Arc::new(Mutex::new(None)),
        }
    }
}

impl App {
    /// One frame of `--screenshot`: counts settled frames, asks for the picture, and closes the
    /// window once it is written (or the wait timed out).
    pub(super) fn exit_shot_step(&mut self, ctx: &egui::Context) {
        let ready = self.is_idle()
            && self.shown_analysis().is_some()
            && self.shown_sim().is_some_and(|s| !s.1.verdict_pending());
        let Some(shot) = self.exit_shot.as_mut() else { return };
        let done = shot.result.lock().map(|r| r.is_some()).unwrap_or(true);
        if done {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            return;
        }
        if shot.started.elapsed() > ExitShot::TIMEOUT {
            if let Ok(mut r) = shot.result.lock() {
                *r = Some(Err(format!("the results were not in after {} s", ExitShot::TIMEOUT.as_secs())));
            }
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            return;
        }
        if !shot.requested {
            shot.settled_frames = if ready { shot.settled_frames + 1 } else { 0 };
            if shot.settled_frames > ExitShot::SETTLE_FRAMES {
                shot.requested = true;
                request_png(ctx, shot.path.clone(), shot.result.clone());
            }
        }
        ctx.request_repaint_after(std::time::Duration::from_millis(50));
    }

    /// Turns presenter mode on or off: zoom, visuals (the previous ones come back on off).
    pub(crate) fn set_present(&mut self, ctx: &egui::Context, on: bool) {
        if on == self.present {
            return;
        }
        if on {
            self.saved_visuals = Some((ctx.zoom_factor(), ctx.global_style().visuals.clone()));
            ctx.set_zoom_factor(PRESENT_ZOOM);
            ctx.set_visuals(present_visuals());
        } else if let Some((z, v)) = self.saved_visuals.take() {
            ctx.set_zoom_factor(z);
            ctx.set_visuals(v);
        }
        self.present = on;
    }

    /// Presenter mode on or off from the next frame (for `--present`, before a window exists).
    pub fn request_present(&mut self, on: bool) {
        self.want_present = Some(on);
    }

    /// Asks the window for a screenshot; the callback writes the PNG.
    pub(super) fn request_shot(&mut self, ctx: &egui::Context) {
        self.shots.count += 1;
        let name = if self.params.sc.name.is_empty() { "pfclab".to_string() } else { self.params.sc.name.clone() };
        let path = self.shots.dir.join(format!("pfclab-{name}-{}.png", self.shots.count));
        request_png(ctx, path, self.shots.last.clone());
    }

    /// The status of the last screenshot, for the lesson bar.
    pub(super) fn shot_message(&self) -> Option<String> {
        let l = self.shots.last.lock().ok()?;
        l.as_ref().map(|r| match r {
            Ok(p) => format!("saved {}", p.display()),
            Err(e) => format!("screenshot failed: {e}"),
        })
    }

    /// Draws `views` in a grid of large cells (one or two columns, as many rows as needed;
    /// with an odd number of views in two columns the first spans both).
    pub(super) fn lesson_views(&mut self, ui: &mut Ui, views: &[View]) {
        for m in self.messages() {
            ui.colored_label(Color32::from_rgb(255, 110, 110), format!("! {m}"));
        }
        if self.shown_analysis().is_none() {
            ui.spinner();
            ui.label("computing…");
            return;
        }
        let cols = if views.len() <= 1 { 1 } else { 2 };
        let rows = views.len().div_ceil(cols).max(1);
        let avail = ui.available_size();
        let gap = ui.spacing().item_spacing;
        let w = ((avail.x - (cols as f32 - 1.0) * gap.x) / cols as f32).max(150.0);
        let h = ((avail.y - (rows as f32 - 1.0) * gap.y) / rows as f32 - 22.0).max(110.0);
        // an odd number of views (presenter mode without a lesson: the time responses;
        // lessons 1, 2 and 6 outside presenter mode): the first one spans both columns
        // instead of leaving half of the last row empty
        let (first, rest) = if cols == 2 && views.len() % 2 == 1 { views.split_at(1) } else { (&views[..0], views) };
        for v in first {
            self.view(ui, *v, 2.0 * w + gap.x, h);
        }
        for row in rest.chunks(cols) {
            ui.horizontal(|ui| {
                for v in row {
                    self.view(ui, *v, w, h);
                }
            });
        }
    }
}
