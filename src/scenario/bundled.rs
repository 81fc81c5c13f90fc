//! The scenarios that ship inside the binary, and how a scenario argument is resolved.
//!
//! Every `scenarios/*.toml` of the source tree is compiled in (by `build.rs`, so a new file
//! is bundled by the next build without a code change). A scenario argument on the command
//! line or in the app is, in this order:
//! 1. a path to an existing file: that file;
//! 2. a name, with or without `.toml`: the file `scenarios/NAME.toml` of the working
//!    directory if there is one (a local copy overrides the bundled one), else the bundled
//!    scenario of that name;
//! 3. anything else is an error that lists the bundled names.
//!
//! `--all` and the app's picker offer the [`catalogue`]: the bundled set plus the files of
//! a `scenarios/` folder in the working directory, a local file replacing the bundled one
//! of the same name.

use super::Scenario;
use crate::error::{read_error, Error, Result};
use std::path::{Path, PathBuf};

include!(concat!(env!("OUT_DIR"), "/bundled_scenarios.rs"));

/// The folder, relative to the working directory, whose files join (and override) the
/// bundled set.
pub const LOCAL_DIR: &str = "scenarios";

/// Where a scenario came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Origin {
    /// Compiled into the binary, by name.
    Bundled(&'static str),
    /// A file on disk.
    File(PathBuf),
}

impl std::fmt::Display for Origin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Origin::Bundled(n) => write!(f, "{n} (bundled)"),
            Origin::File(p) => write!(f, "{}", p.display()),
        }
    }
}

impl Origin {
    /// The TOML text of the scenario.
    pub fn text(&self) -> Result<String> {
        match self {
            Origin::Bundled(n) => bundled_text(n).map(str::to_string).ok_or_else(|| unknown(n)),
            Origin::File(p) => std::fs::read_to_string(p).map_err(|e| read_error("scenario file", p, e)),
        }
    }

    /// Reads and validates the scenario.
    pub fn load(&self) -> Result<Scenario> {
        match self {
            Origin::Bundled(n) => {
                let text = bundled_text(n).ok_or_else(|| unknown(n))?;
                let mut s = Scenario::from_toml_str(text, &format!("bundled {n}.toml"))?;
                // without a `name` key the name is the file stem, as for a file on disk
                if toml::from_str::<toml::Table>(text).ok().is_none_or(|t| !t.contains_key("name")) {
                    s.name = n.to_string();
                }
                Ok(s)
            }
            Origin::File(p) => Scenario::from_file(p),
        }
    }
}

/// The names of the bundled scenarios, sorted.
pub fn bundled_names() -> Vec<&'static str> {
    BUNDLED.iter().map(|(n, _)| *n).collect()
}

/// The text of a bundled scenario by name (with or without `.toml`).
pub(crate) fn bundled_text(name: &str) -> Option<&'static str> {
    let name = name.strip_suffix(".toml").unwrap_or(name);
    BUNDLED.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

fn bundled_origin(name: &str) -> Option<Origin> {
    let name = name.strip_suffix(".toml").unwrap_or(name);
    BUNDLED.iter().find(|(n, _)| *n == name).map(|(n, _)| Origin::Bundled(n))
}

fn unknown(name: &str) -> Error {
    Error::UnknownScenario {
        name: name.to_string(),
        bundled: bundled_names().into_iter().map(str::to_string).collect(),
    }
}

/// One scenario on offer: its name (the file stem), its one-line `description` and where
/// it comes from.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// The file stem, which is what a user types.
    pub name: String,
    /// The `description` key of the file ("" if missing or unreadable).
    pub description: String,
    /// The bundled text or the local file.
    pub origin: Origin,
    /// A local file that replaces the bundled scenario of the same name.
    pub overrides_bundled: bool,
}

/// The `description` key of a scenario text, without validating the rest.
fn description_of(text: &str) -> String {
    toml::from_str::<toml::Table>(text)
        .ok()
        .and_then(|t| t.get("description").and_then(|d| d.as_str()).map(str::to_string))
        .unwrap_or_default()
}

/// The `.toml` files of a folder, sorted; an empty list when the folder does not exist.
fn local_files(dir: &Path) -> Result<Vec<PathBuf>> {
    if !dir.is_dir() {
        return Ok(Vec::new());
    }
    let rd = std::fs::read_dir(dir).map_err(|e| read_error("scenario file", dir, e))?;
    let mut v: Vec<PathBuf> = rd
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.is_file() && p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    Ok(v)
}

/// The bundled scenarios plus the `.toml` files of `local_dir` (if it exists), sorted by
/// name; a local file replaces the bundled scenario of the same name.
pub fn catalogue(local_dir: &Path) -> Result<Vec<Entry>> {
    let mut v: Vec<Entry> = BUNDLED
        .iter()
        .map(|(n, t)| Entry {
            name: n.to_string(),
            description: description_of(t),
            origin: Origin::Bundled(n),
            overrides_bundled: false,
        })
        .collect();
    for p in local_files(local_dir)? {
        let name = p.file_stem().map(|x| x.to_string_lossy().into_owned()).unwrap_or_default();
        let description = std::fs::read_to_string(&p).map(|t| description_of(&t)).unwrap_or_default();
        let e = Entry { name: name.clone(), description, origin: Origin::File(p), overrides_bundled: false };
        match v.iter_mut().find(|x| x.name == name) {
            Some(slot) => *slot = Entry { overrides_bundled: true, ..e },
            None => v.push(e),
        }
    }
    v.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(v)
}

/// Resolves a scenario argument (see the module doc): an existing path, else a name in the
/// local `scenarios/` folder of the working directory, else a bundled name.
pub fn resolve(arg: &Path) -> Result<(Scenario, Origin)> {
    let o = resolve_origin(arg, Path::new(LOCAL_DIR))?;
    Ok((o.load()?, o))
}

/// Where a scenario argument points, with `local_dir` as the local folder.
pub fn resolve_origin(arg: &Path, local_dir: &Path) -> Result<Origin> {
    if arg.is_file() {
        return Ok(Origin::File(arg.to_path_buf()));
    }
    let s = arg.to_string_lossy();
    if arg.exists() {
        return Err(Error::NotAFile { path: arg.to_path_buf() });
    }
    // a name is one path component
    if arg.components().count() == 1 && !s.is_empty() {
        let stem = s.strip_suffix(".toml").unwrap_or(&s);
        let local = local_dir.join(format!("{stem}.toml"));
        if local.is_file() {
            return Ok(Origin::File(local));
        }
        if let Some(o) = bundled_origin(stem) {
            return Ok(o);
        }
    }
    Err(unknown(&s))
}

/// The text of `pfclab scenarios`: every scenario on offer with its description, and which
/// local files replace bundled ones.
pub fn list_text(entries: &[Entry]) -> String {
    use std::fmt::Write;
    let w = entries.iter().map(|e| e.name.len()).max().unwrap_or(0);
    let mut s = String::new();
    for e in entries {
        let from = match (&e.origin, e.overrides_bundled) {
            (Origin::Bundled(_), _) => String::new(),
            (Origin::File(p), true) => format!("  [local file {} overrides the bundled one]", p.display()),
            (Origin::File(p), false) => format!("  [local file {}]", p.display()),
        };
        let _ = writeln!(s, "{:<w$}  {}{}", e.name, e.description, from);
    }
    let _ = writeln!(
        s,
        "\n`pfclab run NAME` / `pfclab gui NAME` use one; `pfclab scenarios show NAME > my.toml` prints one to edit \
         (then `pfclab run my.toml`). Files in a ./{LOCAL_DIR}/ folder join the list and override bundled ones."
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_file_of_the_folder_is_bundled_and_valid() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(LOCAL_DIR);
        let on_disk = local_files(&dir).unwrap();
        assert_eq!(on_disk.len(), BUNDLED.len());
        for p in on_disk {
            let stem = p.file_stem().unwrap().to_string_lossy().into_owned();
            let text = bundled_text(&stem).unwrap_or_else(|| panic!("{stem} not bundled"));
            assert_eq!(text, std::fs::read_to_string(&p).unwrap(), "{stem}: bundled text differs from the file");
            let sc = Origin::Bundled(BUNDLED.iter().find(|(n, _)| *n == stem).unwrap().0).load().unwrap();
            assert_eq!(sc, Scenario::from_file(&p).unwrap(), "{stem}");
        }
    }

    #[test]
    fn bundled_paper_is_the_built_in_default() {
        // `pfclab analyze` without a scenario uses Scenario::paper(); the bundled file must
        // say the same thing (it writes every default out)
        let mut sc = Origin::Bundled("paper").load().unwrap();
        sc.description.clear();
        assert_eq!(sc, Scenario::paper());
    }

    #[test]
    fn resolution_order_path_then_local_then_bundled() {
        let tmp = std::env::temp_dir().join(format!("pfclab-bundled-{}", std::process::id()));
        let local = tmp.join("scenarios");
        std::fs::create_dir_all(&local).unwrap();
        // a bare name: bundled, with or without .toml
        assert_eq!(resolve_origin(Path::new("pi-kp405"), &local).unwrap(), Origin::Bundled("pi-kp405"));
        assert_eq!(resolve_origin(Path::new("pi-kp405.toml"), &local).unwrap(), Origin::Bundled("pi-kp405"));
        // a local file of the same name wins over the bundled one
        let over = local.join("pi-kp405.toml");
        std::fs::write(&over, "description = \"mine\"\n[controller]\ntype = \"pi\"\nkp = 500.0\n").unwrap();
        assert_eq!(resolve_origin(Path::new("pi-kp405"), &local).unwrap(), Origin::File(over.clone()));
        let cat = catalogue(&local).unwrap();
        assert_eq!(cat.len(), BUNDLED.len());
        let e = cat.iter().find(|e| e.name == "pi-kp405").unwrap();
        assert!(e.overrides_bundled && e.description == "mine" && e.origin == Origin::File(over.clone()));
        assert_eq!(e.origin.load().unwrap().controller.kp, 500.0);
        // a new local name joins the list
        std::fs::write(local.join("zz-mine.toml"), "description = \"new\"\n").unwrap();
        assert_eq!(catalogue(&local).unwrap().len(), BUNDLED.len() + 1);
        // an existing path wins over everything
        let f = tmp.join("scenario1-tracking");
        std::fs::write(&f, "[sim]\nt_end = 7.0\n").unwrap();
        assert_eq!(resolve_origin(&f, &local).unwrap(), Origin::File(f.clone()));
        // unknown: the error lists the bundled names
        let e = resolve_origin(Path::new("no-such-scenario"), &local).unwrap_err().to_string();
        assert!(e.contains("no-such-scenario") && e.contains("scenario1-tracking") && e.contains("pi-kp2e5"), "{e}");
        // a path that does not exist is not looked up by name
        assert!(resolve_origin(Path::new("nowhere/pi-kp405.toml"), &local).is_err());
        std::fs::remove_dir_all(&tmp).unwrap();
    }
}
