//! "Serve to browsers" in the Rerun group: the session streamed to every web browser that
//! opens the page of a [`Server`] (Rerun's web viewer), with the URL to open and its QR
//! code for a lecture hall. The server starts with the stream and keeps serving while the
//! app runs (the URL stays valid when streaming is switched off and on), until "stop
//! serving".

use crate::record::serve::{Options, Server};
use egui::{RichText, Ui};
use std::net::{IpAddr, Ipv4Addr};
use std::sync::Arc;

/// Where the session is served, and the server once it runs.
#[derive(Debug, Default)]
pub struct Serving {
    /// "serve to browsers" is the chosen target (the server starts with the stream).
    pub chosen: bool,
    /// Listen on every network of the machine (0.0.0.0), not only on this machine.
    pub network: bool,
    /// Ports and memory limit (the address follows [`Serving::network`]).
    pub opts: Options,
    /// The running server.
    pub server: Option<Arc<Server>>,
    /// The large QR code is shown (a window of its own).
    pub big_qr: bool,
}

impl Serving {
    /// The running server, started first if there is none (a port in use is the error).
    pub fn server(&mut self) -> crate::Result<Arc<Server>> {
        if let Some(s) = &self.server {
            return Ok(s.clone());
        }
        let bind = if self.network { IpAddr::V4(Ipv4Addr::UNSPECIFIED) } else { IpAddr::V4(Ipv4Addr::LOCALHOST) };
        let s = Server::start(Options { bind, ..self.opts })?;
        self.server = Some(s.clone());
        Ok(s)
    }

    /// Takes a server started elsewhere (`pfclab gui --serve`).
    pub fn adopt(&mut self, server: Arc<Server>) {
        self.network = !server.options().bind.is_loopback();
        self.opts = server.options();
        self.chosen = true;
        self.server = Some(server);
    }

    /// The URL to share: the first one on a network when the server listens there, else
    /// the one on this machine.
    pub fn shared_url(&self) -> Option<String> {
        let s = self.server.as_ref()?;
        let urls = s.urls();
        urls.get(1).or(urls.first()).cloned()
    }

    /// The server's URLs, its QR code and what it exposes; "stop serving" (true: asked).
    pub fn ui(&mut self, ui: &mut Ui) -> bool {
        let Some(server) = self.server.clone() else {
            ui.checkbox(&mut self.network, "on the network (0.0.0.0), not only this machine").on_hover_text(
                "students' laptops in the same network open the page; they get read-only views of the session \
                 and no control of the app",
            );
            return false;
        };
        let mut stop = false;
        ui.label(RichText::new("open in a web browser:").small());
        for u in server.urls() {
            ui.horizontal(|ui| {
                if ui.small_button("copy").on_hover_text("copy the URL").clicked() {
                    ui.ctx().copy_text(u.clone());
                }
                ui.add(egui::Label::new(RichText::new(&u).small().monospace()).wrap());
            });
        }
        if server.exposed() {
            let o = server.options();
            ui.label(
                RichText::new(format!(
                    "exposed: ports {} (page) and {} (stream) to every machine that reaches this one; read-only \
                     views, no control of the app",
                    o.web_port, o.grpc_port
                ))
                .small(),
            );
        }
        if let Some(u) = self.shared_url() {
            qr_code(ui, &u, 132.0);
            ui.horizontal(|ui| {
                ui.checkbox(&mut self.big_qr, "large QR code");
                if ui.button("stop serving").clicked() {
                    stop = true;
                }
            });
            if self.big_qr {
                let mut open = true;
                egui::Window::new("Open in a web browser").open(&mut open).resizable(false).show(ui.ctx(), |ui| {
                    qr_code(ui, &u, 480.0);
                    ui.label(RichText::new(&u).monospace());
                });
                self.big_qr = open;
            }
        }
        if stop {
            self.server = None;
            self.big_qr = false;
        }
        stop
    }
}

/// The QR code of `text`, `side` points wide with its quiet zone, black on white.
pub fn qr_code(ui: &mut Ui, text: &str, side: f32) {
    let Ok(qr) = qrcodegen::QrCode::encode_text(text, qrcodegen::QrCodeEcc::Low) else {
        ui.label("(the URL is too long for a QR code)");
        return;
    };
    let quiet = 2;
    let n = qr.size();
    let module = (side / (n + 2 * quiet) as f32).floor().max(1.0);
    let w = module * (n + 2 * quiet) as f32;
    let (rect, resp) = ui.allocate_exact_size(egui::vec2(w, w), egui::Sense::hover());
    resp.on_hover_text(text);
    let p = ui.painter_at(rect);
    p.rect_filled(rect, 0.0, egui::Color32::WHITE);
    for y in 0..n {
        for x in 0..n {
            if qr.get_module(x, y) {
                let min = rect.min + egui::vec2((x + quiet) as f32 * module, (y + quiet) as f32 * module);
                p.rect_filled(egui::Rect::from_min_size(min, egui::vec2(module, module)), 0.0, egui::Color32::BLACK);
            }
        }
    }
}
