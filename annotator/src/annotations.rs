//! `annotations.toml`: a human's corrections, named by episode file so that recording another
//! episode never moves a correction onto a different demo.
//!
//! ```toml
//! jaw_symmetry = 2                 # declarations the demos cannot show
//! [symmetries]
//! bottle = 8
//!
//! [[exclude]]                      # leave an episode out of training
//! episode = "0003.mcap"
//! reason = "dropped the cube"
//!
//! [[boundary]]                     # one edit of one episode's boundaries for one arm (s)
//! episode = "0001.mcap"
//! arm = "left"
//! move = [2.15, 2.40]              # or: add = 5.0 · remove = 7.45 · set = [2.1, 7.2]
//!
//! [[links]]                        # force (true) or suppress (false) a link
//! arm = "left"
//! skill = 1
//! frame = "cube"
//! linked = false
//!
//! [[frames]]                       # pin (true) or exclude (false) a frame
//! arm = "left"
//! skill = 2
//! frame = "right_ee"
//! selected = true
//! ```
//!
//! Files of the first format still load: their `[boundaries]` table (per arm, one list of
//! times per demo, by position) is read as a `set` of every episode's boundaries in the
//! dataset's episode order, and must list every episode.
//!
//! Unknown keys are refused, not ignored: a typo must not silently drop a correction. Every
//! error names the file, the line and the name that does not fit.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dynamac_trainer::overrides::{BoundaryEdit, FrameOverride, LinkOverride};
use dynamac_trainer::{OverrideError, Overrides, TrainError};
use serde::Deserialize;
use thiserror::Error;
use toml::Spanned;

/// A problem in `annotations.toml`, at a line where one can be named.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{}{}: {problem}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct AnnotationError {
    /// The file.
    pub path: PathBuf,
    /// 1-based line of the entry, where known.
    pub line: Option<usize>,
    /// What is wrong, naming the episode, arm, skill or frame.
    pub problem: String,
}

/// What annotations are checked against: the dataset's episodes (file and duration), arms and
/// frames.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetContext {
    /// Episode file names with their durations (seconds), in dataset order.
    pub episodes: Vec<(String, f64)>,
    /// Arm names.
    pub arms: Vec<String>,
    /// Object frame names.
    pub frames: Vec<String>,
}

/// An excluded episode.
#[derive(Debug, Clone, PartialEq)]
pub struct Excluded {
    /// The episode file.
    pub episode: String,
    /// Why.
    pub reason: String,
}

/// Annotations resolved against a dataset.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolved {
    /// The overrides for training, by position among the kept episodes.
    pub overrides: Overrides,
    /// Indices (into the dataset's episodes) of the episodes kept for training.
    pub kept: Vec<usize>,
    /// The episodes left out, with the reason.
    pub excluded: Vec<Excluded>,
    path: PathBuf,
    link_lines: Vec<(LinkOverride, usize)>,
    frame_lines: Vec<(FrameOverride, usize)>,
    boundary_lines: Vec<(String, String, usize)>,
}

impl Resolved {
    /// Annotations of a dataset without an `annotations.toml`: every episode kept.
    pub fn none(path: &Path, ctx: &DatasetContext) -> Self {
        Resolved {
            overrides: Overrides {
                demo_names: ctx.episodes.iter().map(|e| e.0.clone()).collect(),
                ..Overrides::default()
            },
            kept: (0..ctx.episodes.len()).collect(),
            excluded: Vec::new(),
            path: path.into(),
            link_lines: Vec::new(),
            frame_lines: Vec::new(),
            boundary_lines: Vec::new(),
        }
    }

    /// A training error caused by an annotation, as that annotation's error with its line:
    /// a skill or frame that training did not find, a pinned frame that is linked, boundary
    /// edits that do not fit.
    pub fn locate(&self, e: &TrainError) -> Option<AnnotationError> {
        let TrainError::Override(o) = e else {
            return None;
        };
        let at = |line: Option<usize>| AnnotationError {
            path: self.path.clone(),
            line,
            problem: o.to_string(),
        };
        let entry = |arm: &str, skill: usize, frame: Option<&str>| {
            self.link_lines
                .iter()
                .map(|(l, n)| (&l.arm, l.skill, &l.frame, *n))
                .chain(
                    self.frame_lines
                        .iter()
                        .map(|(f, n)| (&f.arm, f.skill, &f.frame, *n)),
                )
                .find(|(a, s, f, _)| {
                    *a == arm && *s == skill && frame.is_none_or(|name| *f == name)
                })
                .map(|(.., n)| n)
        };
        Some(match o {
            OverrideError::UnknownSkill { arm, skill, .. } => at(entry(arm, *skill, None)),
            OverrideError::UnknownFrame {
                arm, skill, frame, ..
            }
            | OverrideError::PinnedButLinked { arm, skill, frame } => {
                at(entry(arm, *skill, Some(frame)))
            }
            OverrideError::Boundaries { arm, problem } => at(self
                .boundary_lines
                .iter()
                .find(|(a, ep, _)| a == arm && problem.starts_with(ep.as_str()))
                .or_else(|| self.boundary_lines.iter().find(|(a, ..)| a == arm))
                .map(|(.., n)| *n)),
            OverrideError::UnknownArm { .. } => at(None),
        })
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    #[serde(default)]
    jaw_symmetry: Option<u32>,
    #[serde(default)]
    symmetries: BTreeMap<String, Spanned<u32>>,
    #[serde(default)]
    exclude: Vec<Spanned<ExcludeEntry>>,
    #[serde(default)]
    boundary: Vec<Spanned<BoundaryEntry>>,
    #[serde(default)]
    links: Vec<Spanned<LinkEntry>>,
    #[serde(default)]
    frames: Vec<Spanned<FrameEntry>>,
    /// The first format: per arm, per demo by position.
    #[serde(default)]
    boundaries: BTreeMap<String, Spanned<Vec<Vec<f64>>>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ExcludeEntry {
    episode: String,
    reason: String,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct BoundaryEntry {
    episode: String,
    arm: String,
    #[serde(rename = "move")]
    move_: Option<[f64; 2]>,
    add: Option<f64>,
    remove: Option<f64>,
    set: Option<Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LinkEntry {
    arm: String,
    skill: usize,
    frame: String,
    linked: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FrameEntry {
    arm: String,
    skill: usize,
    frame: String,
    selected: bool,
}

/// 1-based line of a byte offset.
fn line_of(text: &str, offset: usize) -> usize {
    text.get(..offset)
        .map_or(1, |t| t.matches('\n').count() + 1)
}

/// Reads and checks `annotations.toml` at `path` (absent: no annotations).
pub fn load(path: &Path, ctx: &DatasetContext) -> Result<Resolved, AnnotationError> {
    match std::fs::read_to_string(path) {
        Ok(text) => resolve(path, &text, ctx),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Resolved::none(path, ctx)),
        Err(e) => Err(AnnotationError {
            path: path.into(),
            line: None,
            problem: format!("reading: {e}"),
        }),
    }
}

/// Checks the annotations `text` (of the file at `path`) against the dataset and resolves
/// them for training: symmetries, excluded episodes, boundary edits, link and frame
/// overrides, each checked by a function of its own with the file and line of what is wrong.
pub fn resolve(path: &Path, text: &str, ctx: &DatasetContext) -> Result<Resolved, AnnotationError> {
    let cx = Checker { path, text, ctx };
    let file: File = toml::from_str(text).map_err(|e| {
        let line = e.span().map(|s| line_of(text, s.start));
        cx.fail(line, e.message().to_string())
    })?;
    check_symmetries(&cx, &file)?;
    let (excluded, excluded_at) = resolve_excluded(&cx, &file)?;
    let kept: Vec<usize> = (0..ctx.episodes.len())
        .filter(|i| !excluded_at.contains_key(i))
        .collect();
    let (edits, boundary_lines) = resolve_boundaries(&cx, &file, &excluded_at)?;
    let link_lines = resolve_links(&cx, &file)?;
    let frame_lines = resolve_frames(&cx, &file)?;
    let boundary_edits = edits
        .into_iter()
        .map(|(arm, per_episode)| {
            let per_kept = kept
                .iter()
                .map(|i| per_episode.get(i).cloned().unwrap_or_default())
                .collect();
            (arm, per_kept)
        })
        .collect();
    let overrides = Overrides {
        boundary_edits,
        links: link_lines.iter().map(|(l, _)| l.clone()).collect(),
        frames: frame_lines.iter().map(|(f, _)| f.clone()).collect(),
        symmetries: file
            .symmetries
            .iter()
            .map(|(k, v)| (k.clone(), *v.get_ref()))
            .collect(),
        jaw_symmetry: file.jaw_symmetry,
        demo_names: kept.iter().map(|i| ctx.episodes[*i].0.clone()).collect(),
        ..Overrides::default()
    };
    Ok(Resolved {
        overrides,
        kept,
        excluded,
        path: path.into(),
        link_lines,
        frame_lines,
        boundary_lines,
    })
}

/// Per arm, per dataset episode, the boundary edits in file order.
type Edits = BTreeMap<String, BTreeMap<usize, Vec<BoundaryEdit>>>;

/// The file being resolved, for errors with its path and line and for names checked
/// against the dataset.
struct Checker<'a> {
    path: &'a Path,
    text: &'a str,
    ctx: &'a DatasetContext,
}

impl Checker<'_> {
    fn fail(&self, line: Option<usize>, problem: String) -> AnnotationError {
        AnnotationError {
            path: self.path.into(),
            line,
            problem,
        }
    }

    fn line(&self, s: std::ops::Range<usize>) -> Option<usize> {
        Some(line_of(self.text, s.start))
    }

    fn episode_index(&self, name: &str, at: Option<usize>) -> Result<usize, AnnotationError> {
        self.ctx
            .episodes
            .iter()
            .position(|(e, _)| e == name)
            .ok_or_else(|| {
                let known: Vec<&str> = self.ctx.episodes.iter().map(|e| e.0.as_str()).collect();
                self.fail(
                    at,
                    format!(
                        "no episode `{name}` in the dataset (it has {})",
                        known.join(", ")
                    ),
                )
            })
    }

    fn check_arm(&self, arm: &str, at: Option<usize>) -> Result<(), AnnotationError> {
        if self.ctx.arms.iter().any(|a| a == arm) {
            Ok(())
        } else {
            Err(self.fail(
                at,
                format!(
                    "no arm `{arm}` in the dataset (it has {})",
                    self.ctx.arms.join(", ")
                ),
            ))
        }
    }
}

/// Every symmetry names a frame of the dataset.
fn check_symmetries(cx: &Checker<'_>, file: &File) -> Result<(), AnnotationError> {
    for (name, n) in &file.symmetries {
        if !cx.ctx.frames.contains(name) {
            return Err(cx.fail(
                cx.line(n.span()),
                format!(
                    "symmetry of `{name}`: no such frame (the dataset has {})",
                    cx.ctx.frames.join(", ")
                ),
            ));
        }
    }

    Ok(())
}

/// The excluded episodes, and each one's index with the line that excludes it.
fn resolve_excluded(
    cx: &Checker<'_>,
    file: &File,
) -> Result<(Vec<Excluded>, BTreeMap<usize, usize>), AnnotationError> {
    let mut excluded = Vec::new();
    let mut excluded_at: BTreeMap<usize, usize> = BTreeMap::new();
    for e in &file.exclude {
        let at = cx.line(e.span());
        let i = cx.episode_index(&e.get_ref().episode, at)?;
        if excluded_at.insert(i, at.unwrap_or(0)).is_some() {
            return Err(cx.fail(
                at,
                format!("episode `{}` is excluded twice", e.get_ref().episode),
            ));
        }
        excluded.push(Excluded {
            episode: e.get_ref().episode.clone(),
            reason: e.get_ref().reason.clone(),
        });
    }
    Ok((excluded, excluded_at))
}

/// The boundary edits of both formats (by position and by episode), checked against each
/// episode's duration; an edit of an excluded episode is refused.
#[allow(clippy::type_complexity)]
fn resolve_boundaries(
    cx: &Checker<'_>,
    file: &File,
    excluded_at: &BTreeMap<usize, usize>,
) -> Result<(Edits, Vec<(String, String, usize)>), AnnotationError> {
    // Per arm, per dataset episode: the edits in file order.
    let mut edits: Edits = BTreeMap::new();
    let mut boundary_lines = Vec::new();
    for (arm, lists) in &file.boundaries {
        let at = cx.line(lists.span());
        cx.check_arm(arm, at)?;
        let lists = lists.get_ref();
        if lists.len() != cx.ctx.episodes.len() {
            return Err(cx.fail(
                at,
                format!(
                    "[boundaries] {arm}: {} lists for {} episodes; this first-format table gives every episode's boundaries by position, so it must list them all (or use [[boundary]] entries, which name episodes)",
                    lists.len(),
                    cx.ctx.episodes.len()
                ),
            ));
        }
        for (i, times) in lists.iter().enumerate() {
            check_times(times, cx.ctx.episodes[i].1)
                .map_err(|p| cx.fail(at, format!("{arm}, {}: {p}", cx.ctx.episodes[i].0)))?;
            edits
                .entry(arm.clone())
                .or_default()
                .entry(i)
                .or_default()
                .push(BoundaryEdit::Set(times.clone()));
            boundary_lines.push((arm.clone(), cx.ctx.episodes[i].0.clone(), at.unwrap_or(0)));
        }
    }
    for b in &file.boundary {
        let at = cx.line(b.span());
        let e = b.get_ref();
        let i = cx.episode_index(&e.episode, at)?;
        cx.check_arm(&e.arm, at)?;
        if let Some(ex) = excluded_at.get(&i) {
            return Err(cx.fail(
                at,
                format!(
                    "episode `{}` is excluded (line {ex}); a boundary edit of it would have no effect",
                    e.episode
                ),
            ));
        }
        let duration = cx.ctx.episodes[i].1;
        let edit = match (&e.move_, e.add, e.remove, &e.set) {
            (Some([from, to]), None, None, None) => BoundaryEdit::Move {
                from: *from,
                to: *to,
            },
            (None, Some(t), None, None) => BoundaryEdit::Add(t),
            (None, None, Some(t), None) => BoundaryEdit::Remove(t),
            (None, None, None, Some(ts)) => BoundaryEdit::Set(ts.clone()),
            _ => {
                return Err(cx.fail(
                    at,
                    format!(
                        "boundary edit of `{}` arm `{}` needs exactly one of move = [from, to], add = t, remove = t, set = [t, …]",
                        e.episode, e.arm
                    ),
                ));
            }
        };
        let times: Vec<f64> = match &edit {
            BoundaryEdit::Move { from, to } => vec![*from, *to],
            BoundaryEdit::Add(t) | BoundaryEdit::Remove(t) => vec![*t],
            BoundaryEdit::Set(ts) => ts.clone(),
        };
        let ordered = matches!(edit, BoundaryEdit::Set(_));
        let check = if ordered {
            check_times(&times, duration)
        } else {
            times.iter().try_for_each(|t| check_times(&[*t], duration))
        };
        check.map_err(|p| cx.fail(at, format!("`{}` arm `{}`: {p}", e.episode, e.arm)))?;
        edits
            .entry(e.arm.clone())
            .or_default()
            .entry(i)
            .or_default()
            .push(edit);
        boundary_lines.push((e.arm.clone(), e.episode.clone(), at.unwrap_or(0)));
    }

    Ok((edits, boundary_lines))
}

/// The link overrides with their lines.
fn resolve_links(
    cx: &Checker<'_>,
    file: &File,
) -> Result<Vec<(LinkOverride, usize)>, AnnotationError> {
    let mut link_lines = Vec::new();
    for l in &file.links {
        let at = cx.line(l.span());
        let e = l.get_ref();
        cx.check_arm(&e.arm, at)?;
        link_lines.push((
            LinkOverride {
                arm: e.arm.clone(),
                skill: e.skill,
                frame: e.frame.clone(),
                linked: e.linked,
            },
            at.unwrap_or(0),
        ));
    }
    Ok(link_lines)
}

/// The frame overrides with their lines.
fn resolve_frames(
    cx: &Checker<'_>,
    file: &File,
) -> Result<Vec<(FrameOverride, usize)>, AnnotationError> {
    let mut frame_lines = Vec::new();
    for f in &file.frames {
        let at = cx.line(f.span());
        let e = f.get_ref();
        cx.check_arm(&e.arm, at)?;
        frame_lines.push((
            FrameOverride {
                arm: e.arm.clone(),
                skill: e.skill,
                frame: e.frame.clone(),
                selected: e.selected,
            },
            at.unwrap_or(0),
        ));
    }

    Ok(frame_lines)
}

/// Boundary times must lie inside the episode and, listed together, strictly increase (skills
/// may not overlap or be empty).
fn check_times(times: &[f64], duration: f64) -> Result<(), String> {
    for t in times {
        if !(t.is_finite() && *t > 0.0 && *t < duration) {
            return Err(format!(
                "boundary at {t} s is outside the episode (0 to {duration:.2} s)"
            ));
        }
    }
    if let Some(w) = times.windows(2).find(|w| !(w[1] > w[0])) {
        return Err(format!(
            "boundaries {} s and {} s overlap or are out of order",
            w[0], w[1]
        ));
    }
    Ok(())
}

/// Edits `annotations.toml` the way a person would: entries are appended or changed in place,
/// and every comment, blank line and the order of what the person wrote stay as they were.
/// [`Editor::save`] checks the result against the dataset first and writes nothing when it
/// does not fit; the file is replaced atomically.
#[derive(Debug, Clone)]
pub struct Editor {
    path: PathBuf,
    doc: toml_edit::DocumentMut,
}

impl Editor {
    /// Opens the file (an absent file is an empty one).
    pub fn open(path: &Path) -> Result<Self, AnnotationError> {
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
            Err(e) => {
                return Err(AnnotationError {
                    path: path.into(),
                    line: None,
                    problem: format!("reading: {e}"),
                });
            }
        };
        let doc = text
            .parse::<toml_edit::DocumentMut>()
            .map_err(|e| AnnotationError {
                path: path.into(),
                line: e.span().map(|s| line_of(&text, s.start)),
                problem: e.message().to_string(),
            })?;
        Ok(Self {
            path: path.into(),
            doc,
        })
    }

    /// The `[[key]]` entries; refused when the person wrote `key` as something else (it is
    /// theirs to fix, not ours to overwrite).
    fn tables(&mut self, key: &str) -> Result<&mut toml_edit::ArrayOfTables, AnnotationError> {
        let path = self.path.clone();
        self.doc
            .entry(key)
            .or_insert_with(|| toml_edit::Item::ArrayOfTables(toml_edit::ArrayOfTables::new()))
            .as_array_of_tables_mut()
            .ok_or_else(|| AnnotationError {
                path,
                line: None,
                problem: format!(
                    "`{key}` is not a list of [[{key}]] tables; fix it before editing"
                ),
            })
    }

    /// Leaves `episode` out of training, saying why (replaces an earlier reason).
    pub fn exclude(&mut self, episode: &str, reason: &str) -> Result<(), AnnotationError> {
        let list = self.tables("exclude")?;
        if let Some(t) = list
            .iter_mut()
            .find(|t| t.get("episode").and_then(|v| v.as_str()) == Some(episode))
        {
            t["reason"] = toml_edit::value(reason);
            return Ok(());
        }
        let mut t = toml_edit::Table::new();
        t["episode"] = toml_edit::value(episode);
        t["reason"] = toml_edit::value(reason);
        list.push(t);
        Ok(())
    }

    /// Takes `episode` back into training; whether it was excluded.
    pub fn include(&mut self, episode: &str) -> Result<bool, AnnotationError> {
        let list = self.tables("exclude")?;
        let before = list.len();
        list.retain(|t| t.get("episode").and_then(|v| v.as_str()) != Some(episode));
        Ok(before != list.len())
    }

    /// Appends an edit of `episode`'s boundaries for `arm`.
    pub fn edit_boundary(
        &mut self,
        episode: &str,
        arm: &str,
        edit: &BoundaryEdit,
    ) -> Result<(), AnnotationError> {
        let mut t = toml_edit::Table::new();
        t["episode"] = toml_edit::value(episode);
        t["arm"] = toml_edit::value(arm);
        let times = |v: &[f64]| toml_edit::value(v.iter().copied().collect::<toml_edit::Array>());
        match edit {
            BoundaryEdit::Move { from, to } => t["move"] = times(&[*from, *to]),
            BoundaryEdit::Add(x) => t["add"] = toml_edit::value(*x),
            BoundaryEdit::Remove(x) => t["remove"] = toml_edit::value(*x),
            BoundaryEdit::Set(v) => t["set"] = times(v),
        }
        self.tables("boundary")?.push(t);
        Ok(())
    }

    fn set_decision(
        &mut self,
        key: &str,
        (arm, skill, frame): (&str, usize, &str),
        field: &str,
        v: bool,
    ) -> Result<(), AnnotationError> {
        let list = self.tables(key)?;
        let same = |t: &toml_edit::Table| {
            t.get("arm").and_then(|x| x.as_str()) == Some(arm)
                && t.get("skill").and_then(|x| x.as_integer()) == Some(skill as i64)
                && t.get("frame").and_then(|x| x.as_str()) == Some(frame)
        };
        if let Some(t) = list.iter_mut().find(|t| same(t)) {
            t[field] = toml_edit::value(v);
            return Ok(());
        }
        let mut t = toml_edit::Table::new();
        t["arm"] = toml_edit::value(arm);
        t["skill"] = toml_edit::value(skill as i64);
        t["frame"] = toml_edit::value(frame);
        t[field] = toml_edit::value(v);
        list.push(t);
        Ok(())
    }

    /// Forces (`true`) or suppresses (`false`) a link.
    pub fn set_link(
        &mut self,
        arm: &str,
        skill: usize,
        frame: &str,
        linked: bool,
    ) -> Result<(), AnnotationError> {
        self.set_decision("links", (arm, skill, frame), "linked", linked)
    }

    /// Pins (`true`) or excludes (`false`) a frame.
    pub fn set_frame(
        &mut self,
        arm: &str,
        skill: usize,
        frame: &str,
        selected: bool,
    ) -> Result<(), AnnotationError> {
        self.set_decision("frames", (arm, skill, frame), "selected", selected)
    }

    /// Removes the person's decision on a link (`key` `links`) or a frame (`frames`), so
    /// training decides again; whether there was one.
    fn clear_decision(
        &mut self,
        key: &str,
        (arm, skill, frame): (&str, usize, &str),
    ) -> Result<bool, AnnotationError> {
        let list = self.tables(key)?;
        let before = list.len();
        list.retain(|t| {
            !(t.get("arm").and_then(|x| x.as_str()) == Some(arm)
                && t.get("skill").and_then(|x| x.as_integer()) == Some(skill as i64)
                && t.get("frame").and_then(|x| x.as_str()) == Some(frame))
        });
        Ok(before != list.len())
    }

    /// Lets training decide the link again.
    pub fn clear_link(
        &mut self,
        arm: &str,
        skill: usize,
        frame: &str,
    ) -> Result<bool, AnnotationError> {
        self.clear_decision("links", (arm, skill, frame))
    }

    /// Lets ω selection decide the frame again.
    pub fn clear_frame(
        &mut self,
        arm: &str,
        skill: usize,
        frame: &str,
    ) -> Result<bool, AnnotationError> {
        self.clear_decision("frames", (arm, skill, frame))
    }

    /// The file's text as it would be saved.
    pub fn text(&self) -> String {
        self.doc.to_string()
    }

    /// Checks the edited annotations against the dataset and, only if they fit, replaces the
    /// file through [`dynamac_core::write_atomic`] (a crash or a power cut leaves the old or
    /// the new file, never a part: a person's decisions are the one thing training cannot
    /// recompute).
    pub fn save(&self, ctx: &DatasetContext) -> Result<Resolved, AnnotationError> {
        let text = self.text();
        let resolved = resolve(&self.path, &text, ctx)?;
        dynamac_core::write_atomic(&self.path, text.as_bytes()).map_err(|e| AnnotationError {
            path: self.path.clone(),
            line: None,
            problem: format!("writing: {e}"),
        })?;
        Ok(resolved)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ctx() -> DatasetContext {
        DatasetContext {
            episodes: vec![("0000.mcap".into(), 9.0), ("0001.mcap".into(), 9.5)],
            arms: vec!["left".into(), "right".into()],
            frames: vec!["cube".into()],
        }
    }

    fn err(text: &str) -> AnnotationError {
        resolve(Path::new("a.toml"), text, &ctx()).expect_err(text)
    }

    #[test]
    fn every_bad_line_is_named_with_its_line() {
        let e = err(
            "jaw_symmetry = 2\n[[boundary]]\nepisode = \"0007.mcap\"\narm = \"left\"\nadd = 2.0\n",
        );
        assert_eq!(e.line, Some(2), "{e}");
        assert!(
            e.to_string()
                .starts_with("a.toml:2: no episode `0007.mcap`"),
            "{e}"
        );
        let e = err("[[links]]\narm = \"middle\"\nskill = 0\nframe = \"cube\"\nlinked = true\n");
        assert!(e.problem.contains("no arm `middle`"), "{e}");
        let e = err("\n[[exclude]]\nepisode = \"0000.mcap\"\nreasn = \"typo\"\n");
        assert_eq!(e.line, Some(4), "unknown key refused at its line: {e}");
        assert!(e.problem.contains("reasn"), "{e}");
        let e = err("[[boundary]]\nepisode = \"0000.mcap\"\narm = \"left\"\nadd = 12.0\n");
        assert!(e.problem.contains("outside the episode"), "{e}");
        let e = err("[[boundary]]\nepisode = \"0000.mcap\"\narm = \"left\"\nset = [3.0, 2.0]\n");
        assert!(e.problem.contains("overlap"), "{e}");
        let e =
            err("[[boundary]]\nepisode = \"0000.mcap\"\narm = \"left\"\nadd = 2.0\nremove = 3.0\n");
        assert!(e.problem.contains("exactly one"), "{e}");
        let e = err("[symmetries]\nbotle = 8\n");
        assert_eq!(e.line, Some(2));
        let e = err("[boundaries]\nleft = [[2.0]]\n");
        assert!(e.problem.contains("1 lists for 2 episodes"), "{e}");
    }

    #[test]
    fn edits_follow_their_episode_when_another_is_excluded() {
        let text = "[[exclude]]\nepisode = \"0000.mcap\"\nreason = \"dropped it\"\n\n[[boundary]]\nepisode = \"0001.mcap\"\narm = \"left\"\nmove = [2.0, 2.5]\n";
        let r = resolve(Path::new("a.toml"), text, &ctx()).expect("valid");
        assert_eq!(r.kept, vec![1]);
        assert_eq!(r.overrides.demo_names, vec!["0001.mcap".to_string()]);
        assert_eq!(
            r.overrides.boundary_edits["left"],
            vec![vec![BoundaryEdit::Move { from: 2.0, to: 2.5 }]]
        );
    }

    #[test]
    fn the_first_format_still_loads() {
        let text = "[boundaries]\nleft = [[2.0, 7.0], [2.1, 7.2]]\n\n[[links]]\narm = \"left\"\nskill = 1\nframe = \"cube\"\nlinked = false\n";
        let r = resolve(Path::new("a.toml"), text, &ctx()).expect("valid");
        assert_eq!(
            r.overrides.boundary_edits["left"][1],
            vec![BoundaryEdit::Set(vec![2.1, 7.2])]
        );
        assert_eq!(r.overrides.links.len(), 1);
    }

    #[test]
    fn the_editor_keeps_comments_and_refuses_what_does_not_fit() {
        let dir = tempfile::tempdir().expect("tmp");
        let path = dir.path().join("annotations.toml");
        let original = "# declared by the operator\njaw_symmetry = 2 # parallel jaws\n";
        std::fs::write(&path, original).expect("write");
        let mut ed = Editor::open(&path).expect("open");
        ed.edit_boundary(
            "0001.mcap",
            "left",
            &BoundaryEdit::Move { from: 2.0, to: 2.4 },
        )
        .expect("edit");
        ed.exclude("0000.mcap", "cube slipped").expect("exclude");
        ed.set_link("left", 1, "cube", false).expect("link");
        ed.set_link("left", 1, "cube", true)
            .expect("the same link, changed in place");
        ed.save(&ctx()).expect("save");
        let text = std::fs::read_to_string(&path).expect("read");
        assert!(
            text.starts_with(original),
            "comments and order kept:\n{text}"
        );
        assert!(text.contains("move = [2.0, 2.4]"), "{text}");
        assert_eq!(text.matches("[[links]]").count(), 1, "{text}");
        assert!(text.contains("linked = true"), "{text}");
        let mut bad = Editor::open(&path).expect("open");
        bad.edit_boundary("0009.mcap", "left", &BoundaryEdit::Add(1.0))
            .expect("edit");
        assert!(bad.save(&ctx()).is_err());
        assert_eq!(
            std::fs::read_to_string(&path).expect("read"),
            text,
            "unchanged"
        );
    }
}
