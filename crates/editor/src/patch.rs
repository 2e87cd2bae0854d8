//! Designs of several patches (session version 2): an ordered list of patches, each a region with
//! its own constraint strokes and features, a name, an on/off switch and its curl-reduction
//! setting. Patches apply in order, each designed on the surface the earlier ones produced.
//!
//! ```text
//! { "version": 2, "mesh": {...}, "view": {...},        // as in version 1
//!   "active": k,                                         // 1-based: the patch the page edits
//!   "patches": [ {"name": "...", "enabled": true, "curl_reduction": true,
//!                 "region": ..., "strokes": [...], "features": [...]} ] }   // as in version 1
//! ```
//! A version-1 session is a design of one patch ([`PatchMeta::default`]). A later patch's
//! painted region is kept as faces of the base mesh ([`Session::region_base`]) and put on the
//! patch's surface by [`place_region`]: the faces refined from a painted face belong to it.

use serde_json::{json, Value};
use streamform_solver::feature::Edited;
use streamform_solver::TriMesh;

use crate::session::Session;
use crate::streamlines::Streamlines;

/// The most patches a design may have (a share link is untrusted input).
pub const MAX_PATCHES: usize = 64;

/// The longest patch name kept (characters).
pub const MAX_NAME: usize = 100;

/// A patch's name, switch and settings.
#[derive(Debug, Clone, PartialEq)]
pub struct PatchMeta {
    /// Shown in the patch list ("" reads as "Patch k").
    pub name: String,
    /// Off: the patch is kept but not applied (the next patch works on the surface before it).
    pub enabled: bool,
    /// Paper 3.2's curl-reducing scale (off: s = 1).
    pub curl_reduction: bool,
}

impl Default for PatchMeta {
    fn default() -> Self {
        Self {
            name: String::new(),
            enabled: true,
            curl_reduction: true,
        }
    }
}

/// One patch: its settings and its design (a [`Session`] without mesh, view or other patches).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Patch {
    /// Name, switch, settings.
    pub meta: PatchMeta,
    /// Region, strokes, features and their drawing records.
    pub design: Session,
}

impl Session {
    /// Every patch of the design, in order (the active one at [`Session::active`]).
    pub fn patch_list(&self) -> Vec<Patch> {
        let mut design = self.clone();
        design.mesh = None;
        design.view = None;
        design.others = Vec::new();
        design.active = 0;
        design.patch = PatchMeta::default();
        let mut list = self.others.clone();
        let at = self.active.min(list.len());
        list.insert(
            at,
            Patch {
                meta: self.patch.clone(),
                design,
            },
        );
        list
    }

    /// This session's mesh and view with the given patches, `active` (0-based, clamped) the
    /// one whose design goes in the top-level fields. An empty list makes one empty patch.
    pub fn with_patches(&self, mut list: Vec<Patch>, active: usize) -> Session {
        if list.is_empty() {
            list.push(Patch::default());
        }
        let active = active.min(list.len() - 1);
        let top = list.remove(active);
        Session {
            mesh: self.mesh.clone(),
            view: self.view,
            patch: top.meta,
            others: list,
            active,
            ..top.design
        }
    }

    /// How many patches the design has.
    pub fn patch_count(&self) -> usize {
        self.others.len() + 1
    }
}

/// The name a patch is shown with: its own, or "Patch k" (1-based).
pub fn display_name(meta: &PatchMeta, index: usize) -> String {
    if meta.name.is_empty() {
        format!("Patch {}", index + 1)
    } else {
        meta.name.clone()
    }
}

/// Reads a version-2 session object (one holding "patches").
pub(crate) fn parse_patches(v: &Value) -> Result<Session, String> {
    for k in ["region", "strokes", "features"] {
        if v.get(k).is_some() {
            return Err(format!(
                "a session with \"patches\" keeps its design in them; \"{k}\" is not read at the \
                 top level"
            ));
        }
    }
    let list = v
        .get("patches")
        .and_then(Value::as_array)
        .ok_or("\"patches\" must be an array")?;
    if list.is_empty() {
        return Err("\"patches\" must hold at least one patch".into());
    }
    if list.len() > MAX_PATCHES {
        return Err(format!(
            "the design has {} patches; at most {MAX_PATCHES} are read",
            list.len()
        ));
    }
    let mut patches = Vec::with_capacity(list.len());
    for (i, p) in list.iter().enumerate() {
        patches.push(parse_patch(i, p)?);
    }
    let active = match v.get("active") {
        None => 1,
        Some(a) => a
            .as_u64()
            .filter(|&a| a >= 1 && a as usize <= patches.len())
            .ok_or(format!(
                "\"active\" must be a patch number from 1 to {}",
                patches.len()
            ))? as usize,
    };
    let shell = Session {
        mesh: Session::mesh_ref(v),
        view: Session::view_of(v)?,
        ..Session::default()
    };
    Ok(shell.with_patches(patches, active - 1))
}

/// One entry of "patches"; errors name the patch (number and name).
fn parse_patch(i: usize, p: &Value) -> Result<Patch, String> {
    let name = p
        .get("name")
        .and_then(Value::as_str)
        .unwrap_or("")
        .chars()
        .take(MAX_NAME)
        .collect::<String>();
    let what = if name.is_empty() {
        format!("patch {}", i + 1)
    } else {
        format!("patch {} (\"{name}\")", i + 1)
    };
    if !p.is_object() {
        return Err(format!("{what} must be an object"));
    }
    if p.get("patches").is_some() {
        return Err(format!("{what}: patches do not nest"));
    }
    let flag = |k: &str| -> Result<bool, String> {
        match p.get(k) {
            None => Ok(true),
            Some(b) => b
                .as_bool()
                .ok_or(format!("{what}: {k} must be true or false")),
        }
    };
    let meta = PatchMeta {
        enabled: flag("enabled")?,
        curl_reduction: flag("curl_reduction")?,
        name,
    };
    let design = Session::from_value(p).map_err(|e| format!("{what}: {e}"))?;
    Ok(Patch { meta, design })
}

/// Writes a session as version 2.
pub(crate) fn write_patches(s: &Session) -> Value {
    let patches: Vec<Value> = s
        .patch_list()
        .iter()
        .map(|p| {
            let mut o = p.design.design_value();
            if let Some(m) = o.as_object_mut() {
                m.remove("app");
                m.remove("version");
            }
            o["name"] = json!(p.meta.name);
            o["enabled"] = json!(p.meta.enabled);
            o["curl_reduction"] = json!(p.meta.curl_reduction);
            o
        })
        .collect();
    let mut v = json!({"app": "streamform", "version": 2, "active": s.active + 1,
                       "patches": patches});
    if let Some(m) = &s.mesh {
        v["mesh"] = json!({"name": m.name, "hash": m.hash, "builtin": m.builtin});
    }
    if let Some(w) = s.view {
        v["view"] = json!({"yaw": w.yaw, "pitch": w.pitch, "distance": w.distance,
                           "target": w.target});
    }
    v
}

/// A patch's design solved on its surface, or why it could not be.
#[derive(Debug, Default)]
pub struct Solved {
    /// The design and its solves (empty when the patch is off or failed).
    pub streamlines: Streamlines,
    /// Why the patch could not be applied (it is then left out: the next patch works on the
    /// surface before it); the message names the patch.
    pub problem: Option<String>,
}

/// The surface after `solved` patches: the last applied one's edited mesh, or `base`.
pub fn surface_after<'a>(base: &'a TriMesh, solved: &'a [Solved]) -> &'a TriMesh {
    last_edited(solved).map_or(base, |e| &e.mesh)
}

/// The edited mesh of the last applied patch among `solved` that has one.
pub fn last_edited(solved: &[Solved]) -> Option<&Edited> {
    solved
        .iter()
        .rev()
        .filter(|s| s.problem.is_none())
        .find_map(|s| s.streamlines.edited())
}

/// The face of `base` each face of the surface after `solved` ([`surface_after`]) lies in:
/// every applied patch's edited mesh splits the faces of the surface it was applied to.
pub fn origin_after(base: &TriMesh, solved: &[Solved]) -> Vec<u32> {
    let mut origin: Vec<u32> = (0..base.face_count() as u32).collect();
    for s in solved.iter().filter(|s| s.problem.is_none()) {
        if let Some(e) = s.streamlines.edited() {
            origin = e
                .face_origin
                .iter()
                .map(|&o| origin.get(o as usize).copied().unwrap_or(u32::MAX))
                .collect();
        }
    }
    origin
}

/// The faces of a surface whose faces lie in the base mesh's faces `origin` (see
/// [`origin_after`]) that lie in one of the base faces `painted`.
pub fn faces_in(painted: &[u32], origin: &[u32]) -> Vec<u32> {
    let n = origin
        .iter()
        .filter(|&&o| o != u32::MAX)
        .map(|&o| o as usize + 1)
        .max()
        .unwrap_or(0);
    let mut mark = vec![false; n];
    for &b in painted {
        if let Some(m) = mark.get_mut(b as usize) {
            *m = true;
        }
    }
    (0..origin.len() as u32)
        .filter(|&f| mark.get(origin[f as usize] as usize) == Some(&true))
        .collect()
}

/// `design` with its region put on the surface after `solved` (on `base`): a painted region
/// kept as base faces ([`Session::region_base`]) becomes the surface's faces that lie in them.
pub fn place_region(
    base: &TriMesh,
    solved: &[Solved],
    design: &Session,
) -> Result<Session, String> {
    let Some(painted) = &design.region_base else {
        return Ok(design.clone());
    };
    if let Some(&f) = painted.iter().find(|&&f| f as usize >= base.face_count()) {
        return Err(format!(
            "its painted region names face {f}, and the model has {} faces",
            base.face_count()
        ));
    }
    let faces = faces_in(painted, &origin_after(base, solved));
    if faces.is_empty() {
        return Err("its painted region is empty".into());
    }
    Ok(Session {
        region: streamform_solver::region::RegionSpec::Faces(faces),
        ..design.clone()
    })
}

/// Solves `patch` (the `index`-th, 0-based) into `into` on the surface the patches `before` it
/// made on `base` (reusing its region's solver when the surface and region are unchanged). An
/// off patch is cleared; a failed one keeps the failure's message, naming the patch.
pub fn solve_patch(
    into: &mut Solved,
    base: &TriMesh,
    before: &[Solved],
    patch: &Patch,
    index: usize,
) {
    into.problem = None;
    if !patch.meta.enabled {
        into.streamlines.clear();
        return;
    }
    let surface = surface_after(base, before);
    let d = match place_region(base, before, &patch.design) {
        Ok(d) => d,
        Err(e) => {
            into.streamlines.clear();
            into.problem = Some(format!(
                "{} could not be applied ({e}); it is left out until it is edited",
                display_name(&patch.meta, index)
            ));
            return;
        }
    };
    let d = &d;
    let empty = d.strokes.is_empty()
        && d.features.is_empty()
        && d.region == streamform_solver::region::RegionSpec::All;
    let result = if empty && index > 0 {
        // A new patch before its region is chosen does nothing.
        into.streamlines.clear();
        Ok(())
    } else {
        into.streamlines.set_scale(patch.meta.curl_reduction);
        into.streamlines.load_session(surface, d)
    };
    if let Err(e) = result {
        into.streamlines.clear();
        if empty {
            // An empty first patch on a mesh that is not a disc: nothing to apply yet.
            return;
        }
        into.problem = Some(format!(
            "{} could not be applied ({e}); it is left out until it is edited",
            display_name(&patch.meta, index)
        ));
    }
}

/// Keeps `into` (patch `patch`, solved before on another surface) on the surface the patches
/// `before` it made on `base` without solving it again, when the surface changed only away from
/// its region ([`Streamlines::rebase`]): its design and features stay, its edited region is put
/// into the surface. Returns whether it was kept (`false`: solve it with [`solve_patch`]).
pub fn rebase_patch(into: &mut Solved, base: &TriMesh, before: &[Solved], patch: &Patch) -> bool {
    if into.problem.is_some() {
        return false;
    }
    let surface = surface_after(base, before);
    if patch.design.region_base.is_some() {
        // A painted region lies on other faces of a changed surface: kept only where they
        // are the faces its design was solved on.
        let placed = place_region(base, before, &patch.design);
        if placed.map(|d| d.region).ok().as_ref() != into.streamlines.region_spec() {
            return false;
        }
    }
    if !into.streamlines.has_region() {
        // Off, or not given a region yet: it applies nothing on any surface.
        return !patch.meta.enabled
            || patch.design.region == streamform_solver::region::RegionSpec::All
                && patch.design.strokes.is_empty()
                && patch.design.features.is_empty();
    }
    patch.meta.enabled && into.streamlines.rebase(surface)
}

/// Solves every patch of a session in order on `base` (the CLI's `edit` and `replay`).
pub fn solve_all(base: &TriMesh, s: &Session) -> Vec<Solved> {
    let mut out: Vec<Solved> = Vec::new();
    for (i, p) in s.patch_list().iter().enumerate() {
        let mut slot = Solved::default();
        solve_patch(&mut slot, base, &out, p, i);
        out.push(slot);
    }
    out
}
