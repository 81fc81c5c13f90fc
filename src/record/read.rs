//! Reading a written .rrd back with Rerun's own decoder: what the tests and
//! `pfclab record --verify` check. Results are plain values (strings, numbers).

use crate::error::{Error, Result};
use rerun::external::arrow::array::Array;
use rerun::log::{Chunk, LogMsg};
use rerun::Loggable;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::sync::Arc;

/// The decoded contents of an .rrd file.
pub struct Rrd {
    /// Chunks of the recording stores (not the blueprint).
    chunks: Vec<Chunk>,
    /// Chunks of the blueprint stores.
    blueprint: Vec<Chunk>,
    /// Number of blueprint chunks.
    pub blueprint_chunks: usize,
    /// Number of blueprint activation commands.
    pub blueprint_activations: usize,
    /// Number of recording stores (SetStoreInfo of kind Recording).
    pub recordings: usize,
    /// File size \[bytes\].
    pub bytes: u64,
}

fn ent(c: &Chunk) -> String {
    c.entity_path().to_string().trim_start_matches('/').to_string()
}

/// Every text of component `comp` in a chunk, row after row.
fn texts(c: &Chunk, comp: &str) -> Vec<String> {
    c.components()
        .0
        .values()
        .filter(|col| col.descriptor.component.as_str() == comp)
        .flat_map(|col| {
            let la = &col.list_array;
            (0..la.len())
                .filter(|i| !la.is_null(*i))
                .filter_map(|i| rerun::components::Text::from_arrow(&*la.value(i)).ok())
                .flatten()
                .map(|t| t.as_str().to_string())
                .collect::<Vec<_>>()
        })
        .collect()
}

/// One decoded row: its time on the timeline asked for (0 for static data) and the
/// component's array of that row.
type Row = (i64, rerun::external::arrow::array::ArrayRef);

impl Rrd {
    /// Decodes a whole file; an unreadable or non-Rerun file is an error naming it.
    pub fn open(path: &Path) -> Result<Rrd> {
        let file = std::fs::File::open(path).map_err(|e| crate::error::read_error("the recording", path, e))?;
        let bytes = file.metadata().map(|m| m.len()).unwrap_or(0);
        let mut r = Rrd {
            chunks: vec![],
            blueprint: vec![],
            blueprint_chunks: 0,
            blueprint_activations: 0,
            recordings: 0,
            bytes,
        };
        for msg in re_log_encoding::DecoderApp::decode_lazy(std::io::BufReader::new(file)) {
            match msg.map_err(|e| Error::NotARecording { path: path.to_path_buf(), source: Arc::new(e) })? {
                LogMsg::SetStoreInfo(info) => {
                    if info.info.store_id.is_recording() {
                        r.recordings += 1;
                    }
                }
                LogMsg::ArrowMsg(store, msg) => {
                    let chunk = Chunk::from_arrow_msg(&msg)
                        .map_err(|e| Error::BadChunk { path: path.to_path_buf(), source: Arc::new(e) })?;
                    if store.is_blueprint() {
                        r.blueprint_chunks += 1;
                        r.blueprint.push(chunk);
                    } else {
                        r.chunks.push(chunk);
                    }
                }
                LogMsg::BlueprintActivationCommand(_) => r.blueprint_activations += 1,
            }
        }
        Ok(r)
    }

    /// A blueprint was sent and activated.
    pub fn has_blueprint(&self) -> bool {
        self.blueprint_chunks > 0 && self.blueprint_activations > 0
    }

    /// All entity paths with data (without the leading `/`).
    pub fn entity_paths(&self) -> BTreeSet<String> {
        self.chunks.iter().filter(|c| c.num_rows() > 0).map(ent).collect()
    }

    /// The recorded content without what differs between two recordings of the same data
    /// (store and row ids, chunking, the wall-clock `log_time`, the `log_tick` counter and the
    /// start time among the `__properties`):
    /// one sorted list of rows per "entity component", each row its times on the other
    /// timelines and its value. Two runs on the same inputs give equal contents.
    pub fn content(&self) -> BTreeMap<String, Vec<String>> {
        let mut out: BTreeMap<String, Vec<String>> = BTreeMap::new();
        // `__properties` holds the recording's wall-clock start time
        for c in self.chunks.iter().filter(|c| !ent(c).starts_with("__properties")) {
            let tls: Vec<(String, Vec<i64>)> = c
                .timelines()
                .iter()
                .filter(|(k, _)| !matches!(k.as_str(), "log_time" | "log_tick"))
                .map(|(k, col)| (k.as_str().to_string(), col.times_raw().to_vec()))
                .collect();
            for col in c.components().0.values() {
                let key = format!("{} {}", ent(c), col.descriptor.component.as_str());
                let la = &col.list_array;
                let rows = out.entry(key).or_default();
                for i in 0..la.len() {
                    let times: Vec<String> =
                        tls.iter().map(|(k, t)| format!("{k}={}", t.get(i).copied().unwrap_or_default())).collect();
                    let value = if la.is_null(i) { "null".to_string() } else { format!("{:?}", la.value(i)) };
                    rows.push(format!("{} {value}", times.join(",")));
                }
            }
        }
        out.values_mut().for_each(|v| v.sort());
        out
    }

    /// All timelines.
    pub fn timelines(&self) -> BTreeSet<String> {
        self.chunks.iter().flat_map(|c| c.timelines().keys().map(|k| k.as_str().to_string())).collect()
    }

    fn of<'a>(&'a self, entity: &'a str) -> impl Iterator<Item = &'a Chunk> + 'a {
        let e = entity.trim_start_matches('/');
        self.chunks.iter().filter(move |c| ent(c) == e)
    }

    /// Rows of `entity` on `timeline`.
    pub fn rows(&self, entity: &str, timeline: &str) -> usize {
        self.of(entity).filter(|c| c.timelines().keys().any(|k| k.as_str() == timeline)).map(|c| c.num_rows()).sum()
    }

    /// Static rows of `entity`.
    pub fn static_rows(&self, entity: &str) -> usize {
        self.of(entity).filter(|c| c.is_static()).map(|c| c.num_rows()).sum()
    }

    /// The rows of one component (e.g. `Scalars:scalars`) of `entity`, sorted by their time on
    /// `timeline` (`None`: the static rows).
    fn rows_of(&self, entity: &str, component: &str, timeline: Option<&str>) -> Vec<Row> {
        let mut out = Vec::new();
        for c in self.of(entity) {
            let times: Option<Vec<i64>> = match timeline {
                None if c.is_static() => Some(vec![0; c.num_rows()]),
                None => None,
                Some(tl) => {
                    c.timelines().iter().find(|(k, _)| k.as_str() == tl).map(|(_, col)| col.times_raw().to_vec())
                }
            };
            let Some(times) = times else { continue };
            for col in c.components().0.values() {
                if col.descriptor.component.as_str() != component {
                    continue;
                }
                let la = &col.list_array;
                for (i, t) in times.iter().enumerate().take(la.len()) {
                    if !la.is_null(i) {
                        out.push((*t, la.value(i)));
                    }
                }
            }
        }
        out.sort_by_key(|r| r.0);
        out
    }

    /// (time, instances) of one component of `entity`, each row decoded as `C` (nothing where
    /// it is not one) and each instance made a plain value by `f`.
    fn instances<C: Loggable, T>(
        &self,
        entity: &str,
        component: &str,
        timeline: Option<&str>,
        f: impl Fn(C) -> T,
    ) -> Vec<(i64, Vec<T>)> {
        self.rows_of(entity, component, timeline)
            .into_iter()
            .map(|(t, a)| (t, C::from_arrow(&*a).unwrap_or_default().into_iter().map(&f).collect()))
            .collect()
    }

    /// (time, value) of a Scalars entity with one scalar per row.
    pub fn scalars(&self, entity: &str, timeline: &str) -> Vec<(i64, f64)> {
        self.rows_of(entity, "Scalars:scalars", Some(timeline))
            .into_iter()
            .flat_map(|(t, a)| {
                rerun::components::Scalar::from_arrow(&*a).unwrap_or_default().into_iter().map(move |s| (t, s.0 .0))
            })
            .collect()
    }

    /// (time, shape, values) of a tensor component, e.g. `BarChart:values` or `Tensor:data`.
    pub fn tensors(&self, entity: &str, component: &str, timeline: Option<&str>) -> Vec<(i64, Vec<u64>, Vec<f64>)> {
        use rerun::TensorBuffer as B;
        self.rows_of(entity, component, timeline)
            .into_iter()
            .flat_map(|(t, a)| {
                rerun::components::TensorData::from_arrow(&*a).unwrap_or_default().into_iter().map(move |td| {
                    let v: Vec<f64> = match &td.0.buffer {
                        B::F64(b) => b.to_vec(),
                        B::F32(b) => b.iter().map(|x| *x as f64).collect(),
                        _ => vec![],
                    };
                    (t, td.0.shape.to_vec(), v)
                })
            })
            .collect()
    }

    /// (time, points) of a Points2D entity.
    pub fn positions(&self, entity: &str, timeline: Option<&str>) -> Vec<(i64, Vec<[f32; 2]>)> {
        self.instances(entity, "Points2D:positions", timeline, |p: rerun::components::Position2D| [p.x(), p.y()])
    }

    /// The static text of a TextDocument entity.
    pub fn text(&self, entity: &str) -> Option<String> {
        self.rows_of(entity, "TextDocument:text", None).into_iter().next().and_then(|(_, a)| {
            rerun::components::Text::from_arrow(&*a).ok()?.into_iter().next().map(|t| t.as_str().to_string())
        })
    }

    /// The views of the blueprint: (class, origin, display name), e.g.
    /// ("TimeSeries", "/", "error e [rad/s]"), sorted.
    pub fn blueprint_views(&self) -> Vec<(String, String, String)> {
        let text = |c: &Chunk, comp: &str| -> Option<String> {
            let col = c.components().0.values().find(|col| col.descriptor.component.as_str() == comp)?;
            let la = &col.list_array;
            (0..la.len())
                .rev()
                .filter(|i| !la.is_null(*i))
                .find_map(|i| rerun::components::Text::from_arrow(&*la.value(i)).ok()?.into_iter().next())
                .map(|t| t.as_str().to_string())
        };
        let mut by_view: BTreeMap<String, (Option<String>, Option<String>, Option<String>)> = BTreeMap::new();
        for c in &self.blueprint {
            let e = ent(c);
            if !e.starts_with("view/") || e.matches('/').count() != 1 {
                continue;
            }
            let v = by_view.entry(e).or_default();
            v.0 = v.0.take().or_else(|| text(c, "ViewBlueprint:class_identifier"));
            v.1 = v.1.take().or_else(|| text(c, "ViewBlueprint:space_origin"));
            v.2 = v.2.take().or_else(|| text(c, "ViewBlueprint:display_name"));
        }
        let mut out: Vec<_> = by_view
            .into_values()
            .filter_map(|(c, o, n)| Some((c?, o.unwrap_or_default(), n.unwrap_or_default())))
            .collect();
        out.sort();
        out
    }

    /// What every view of the blueprint selects: (class, display name, queries), the queries
    /// being the `+ …` expressions of its contents with `$origin` put in (e.g.
    /// `/cases/paper/signals/omega_0`, or `/report/**` for a view of its origin's subtree),
    /// sorted by view.
    pub fn blueprint_view_queries(&self) -> Vec<(String, String, Vec<String>)> {
        // view/<id> → (class, origin, name, queries)
        let mut views: BTreeMap<String, (Option<String>, Option<String>, Option<String>, Vec<String>)> =
            BTreeMap::new();
        for c in &self.blueprint {
            let e = ent(c);
            let parts: Vec<&str> = e.split('/').collect();
            match parts.as_slice() {
                ["view", id] => {
                    let v = views.entry(format!("view/{id}")).or_default();
                    v.0 = v.0.take().or_else(|| texts(c, "ViewBlueprint:class_identifier").pop());
                    v.1 = v.1.take().or_else(|| texts(c, "ViewBlueprint:space_origin").pop());
                    v.2 = v.2.take().or_else(|| texts(c, "ViewBlueprint:display_name").pop());
                }
                ["view", id, "ViewContents"] => {
                    views.entry(format!("view/{id}")).or_default().3.extend(texts(c, "ViewContents:query"))
                }
                _ => {}
            }
        }
        views
            .into_values()
            .filter_map(|(class, origin, name, queries)| {
                let origin = origin.unwrap_or_else(|| "/".into());
                let origin = origin.trim_end_matches('/');
                let q = queries
                    .iter()
                    .flat_map(|q| {
                        q.lines()
                            .map(str::trim)
                            .filter(|l| !l.is_empty() && !l.starts_with('-'))
                            .map(|l| l.trim_start_matches('+').trim().replace("$origin", origin))
                            .collect::<Vec<_>>()
                    })
                    .collect();
                Some((class?, name.unwrap_or_default(), q))
            })
            .collect()
    }

    /// The entities with data that a view query (`/x/y`, `/x/y/**`) selects.
    pub fn matching(&self, query: &str) -> Vec<String> {
        let (path, subtree) = match query.strip_suffix("/**").or_else(|| query.strip_suffix("**")) {
            Some(p) => (p.trim_matches('/'), true),
            None => (query.trim_matches('/'), false),
        };
        self.entity_paths()
            .into_iter()
            .filter(|e| e == path || (subtree && (path.is_empty() || e.starts_with(&format!("{path}/")))))
            .collect()
    }

    /// The `<case>`s of the entity paths `cases/<case>/…` ([`super::case_slugs`]).
    pub fn cases(&self) -> BTreeSet<String> {
        self.entity_paths()
            .iter()
            .filter_map(|e| e.strip_prefix("cases/"))
            .filter_map(|e| e.split('/').next())
            .map(str::to_string)
            .collect()
    }

    /// The blueprint path (`view/<id>`) of the view of `class` with `origin`.
    pub fn blueprint_view_path(&self, class: &str, origin: &str) -> Option<String> {
        let mut classes: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        let mut origins: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        for c in &self.blueprint {
            let e = ent(c);
            if e.starts_with("view/") && e.matches('/').count() == 1 {
                classes.entry(e.clone()).or_default().extend(texts(c, "ViewBlueprint:class_identifier"));
                origins.entry(e).or_default().extend(texts(c, "ViewBlueprint:space_origin"));
            }
        }
        classes
            .into_iter()
            .find(|(e, cl)| cl.contains(class) && origins.get(e).is_some_and(|o| o.contains(origin)))
            .map(|(e, _)| e)
    }

    /// The 3-vectors (`[f32; 3]` per instance) of a blueprint component at `entity`, e.g.
    /// `view/<id>/EyeControls3D` and `EyeControls3D:position`.
    pub fn blueprint_vec3(&self, entity: &str, component: &str) -> Vec<[f32; 3]> {
        self.blueprint
            .iter()
            .filter(|c| ent(c) == entity.trim_start_matches('/'))
            .flat_map(|c| {
                c.components()
                    .0
                    .values()
                    .filter(|col| col.descriptor.component.as_str() == component)
                    .map(|col| col.list_array.clone())
                    .collect::<Vec<_>>()
            })
            .flat_map(|la| (0..la.len()).filter(|i| !la.is_null(*i)).map(|i| la.value(i)).collect::<Vec<_>>())
            .flat_map(|a| {
                rerun::components::Position3D::from_arrow(&*a)
                    .unwrap_or_default()
                    .into_iter()
                    .map(|p| [p.x(), p.y(), p.z()])
            })
            .collect()
    }

    /// The blueprint components logged at `entity` (e.g. `EyeControls3D:position`).
    pub fn blueprint_components(&self, entity: &str) -> BTreeSet<String> {
        self.blueprint
            .iter()
            .filter(|c| ent(c) == entity.trim_start_matches('/'))
            .flat_map(|c| {
                c.components().0.values().map(|col| col.descriptor.component.as_str().to_string()).collect::<Vec<_>>()
            })
            .collect()
    }

    /// (time, 3-vectors) of a component of `entity` whose instances are 3-vectors
    /// (`Cylinders3D:centers`, `Points3D:positions`, `EyeControls3D:position`, …).
    pub fn vec3s(&self, entity: &str, component: &str, timeline: Option<&str>) -> Vec<(i64, Vec<[f32; 3]>)> {
        self.instances(entity, component, timeline, |p: rerun::components::Position3D| [p.x(), p.y(), p.z()])
    }

    /// (time, strips) of a LineStrips3D entity.
    pub fn strips3d(&self, entity: &str, timeline: Option<&str>) -> Vec<(i64, Vec<Vec<[f32; 3]>>)> {
        self.instances(entity, "LineStrips3D:strips", timeline, |s: rerun::components::LineStrip3D| {
            s.0.iter().map(|p| [p.x(), p.y(), p.z()]).collect()
        })
    }

    /// (time, colours as 0xRRGGBBAA) of a `…:colors` component of `entity`.
    pub fn colors(&self, entity: &str, component: &str, timeline: Option<&str>) -> Vec<(i64, Vec<u32>)> {
        self.instances(entity, component, timeline, |c: rerun::components::Color| c.0 .0)
    }

    /// The static labels of `entity` (e.g. `Points3D:labels`).
    pub fn labels(&self, entity: &str, component: &str) -> Vec<String> {
        self.rows_of(entity, component, None)
            .into_iter()
            .flat_map(|(_, a)| {
                rerun::components::Text::from_arrow(&*a).unwrap_or_default().into_iter().map(|t| t.as_str().to_string())
            })
            .collect()
    }

    /// Rows per timeline over all entities (static rows under `static`).
    pub fn rows_per_timeline(&self) -> BTreeMap<String, usize> {
        let mut m = BTreeMap::new();
        for c in &self.chunks {
            if c.is_static() {
                *m.entry("static".to_string()).or_insert(0) += c.num_rows();
            }
            for k in c.timelines().keys() {
                *m.entry(k.as_str().to_string()).or_insert(0) += c.num_rows();
            }
        }
        m
    }
}

/// The parts of a case's entity paths: `cases/<case>/{signals,shaft,verdict}/…`.
const CASE_PARTS: [&str; 3] = ["signals", "shaft", "verdict"];

/// Reads `path` back and checks that it holds a recording with data, the report and an
/// active blueprint whose every view shows data, with the per-case data in the one shape
/// `cases/<case>/{signals,shaft,verdict}/…` (none of it at the top, whatever the number of
/// cases); returns a one-line summary.
pub fn verify(path: &Path) -> Result<String> {
    let r = Rrd::open(path)?;
    let bad = |reason: &str| Error::IncompleteRecording { path: path.to_path_buf(), reason: reason.to_string() };
    if r.recordings == 0 {
        return Err(bad("no recording in the file"));
    }
    if r.entity_paths().is_empty() {
        return Err(bad("the recording holds no data"));
    }
    if r.text("report").is_none_or(|t| t.is_empty()) {
        return Err(bad("no report (TextDocument at /report)"));
    }
    let views = r.blueprint_views();
    if !r.has_blueprint() || views.is_empty() {
        return Err(bad("no blueprint (default layout) with views"));
    }
    let ents = r.entity_paths();
    if let Some(e) = ents.iter().find(|e| CASE_PARTS.iter().any(|p| e.split('/').next() == Some(p))) {
        return Err(bad(&format!("per-case data at the top ({e}); it belongs under cases/<case>/")));
    }
    if let Some(e) =
        ents.iter().find(|e| e.starts_with("cases/") && !CASE_PARTS.iter().any(|p| e.split('/').nth(2) == Some(p)))
    {
        return Err(bad(&format!("{e} is not of the shape cases/<case>/{{{}}}/…", CASE_PARTS.join(","))));
    }
    for (class, name, queries) in r.blueprint_view_queries() {
        if queries.is_empty() {
            return Err(bad(&format!("the {class} view '{name}' has no contents")));
        }
        if let Some(q) = queries.iter().find(|q| r.matching(q).is_empty()) {
            return Err(bad(&format!("the {class} view '{name}' shows an entity that has no data: {q}")));
        }
    }
    let rows: Vec<String> = r.rows_per_timeline().iter().map(|(k, v)| format!("{k} {v}")).collect();
    let cases = r.cases();
    Ok(format!(
        "{}: ok, {} entities, {} case(s) under cases/, rows: {}, blueprint with {} views, {:.2} MB",
        path.display(),
        ents.len(),
        cases.len(),
        rows.join(", "),
        views.len(),
        r.bytes as f64 / 1e6
    ))
}
