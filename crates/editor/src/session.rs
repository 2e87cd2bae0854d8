//! The session file: region, constraint strokes and features, as JSON. The same format is the
//! CLI's `STROKES.json` / `SESSION.json`, the page's saved `*.streamform.json` and its older
//! (`#s=`) share links; short links (`#z=`) are [`crate::link`]'s binary form of it.
//!
//! ```text
//! { "version": 1,                                  // optional; files from newer versions are refused
//!   "mesh": {"name": "...", "hash": "...", "builtin": true},       // optional
//!   "region": "all" | {"seed": [x,y,z], "geodesic_radius": r} | {"seed": [x,y,z], "rings": n}
//!           | {"faces": [i, ...]} | {"base_faces": [i, ...]},
//!   "strokes": [ {"family": "u" | "v", "points": [[x,y,z], ...], "input": INPUT} ],
//!   "features": [ {"stroke": [[x,y,z], ...], "family": "u" | "v" | "auto",
//!                  "direction": "normal" | [x,y,z], "across": "bump" | ... | [[t,h], ...],
//!                  "width": w, "uv_scale": [a,b], "uv_offset": [c,d], "enabled": true,
//!                  "input": INPUT} ] }
//! INPUT (optional; how the stroke was drawn on the page, see [`PointerInput`]):
//!   {"device": "mouse" | "pen" | "touch", "samples": [[x, y, pressure, t_ms], ...],
//!    "view": {"yaw": a, "pitch": b, "distance": d, "target": [x,y,z]},
//!    "fov_y": radians, "viewport": [width, height]}
//! ```
//! That is version 1, a design of one patch; version 2 holds several patches (each the fields
//! above with a name, an on/off switch and its curl-reduction setting): see [`crate::patch`].
//! `"faces"` are faces of the surface the patch is designed on (the base mesh for the first
//! patch, what the earlier patches made for a later one: files saved before `"base_faces"` keep
//! their later patches' painted regions so); `"base_faces"`, a later patch's painted region, are
//! faces of the base mesh, and the patch's region is every face of its surface that lies in one
//! of them (refined from it), so editing an earlier patch keeps it where it was painted.
//! `points` (the surface samples) are what the design is computed from, so a session replays
//! exactly; `input` records the drawing itself.
//! Parsing validates shapes and numbers and says where a file is wrong; the solver validates the
//! geometry.

use serde_json::{json, Map, Value};
use streamform_solver::feature::{Direction, FamilyChoice, FeatureSpec, Profile};
use streamform_solver::region::RegionSpec;
use streamform_solver::stroke::{Family, StrokeInput};

pub use crate::patch::{Patch, PatchMeta, MAX_PATCHES};

/// Newest session version this build reads, and the one it writes for a design of several
/// patches (or of one patch with a name, switch or setting of its own); a plain one-patch design
/// is written as version 1, which older builds read.
pub const VERSION: u64 = 2;

/// Limits against hostile files (a share link is untrusted input).
const MAX_STROKES: usize = 1000;
const MAX_POINTS: usize = 100_000;
const MAX_FACES: usize = 10_000_000;
/// The largest magnitude any coordinate, distance or scale in a session may have (model units).
/// Beyond it the page's single-precision views overflow and the solver's squares lose all
/// precision; a session's numbers past it come from a damaged or hostile file.
pub const MAX_MAGNITUDE: f64 = 1e30;

/// Whether `x` is finite and within [`MAX_MAGNITUDE`].
pub fn in_range(x: f64) -> bool {
    x.is_finite() && x.abs() <= MAX_MAGNITUDE
}

/// Which mesh a session was made on.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MeshRef {
    /// File name (or the built-in model's name).
    pub name: String,
    /// Content hash of the mesh (see [`mesh_hash`]).
    pub hash: String,
    /// Whether it is the built-in demo model.
    pub builtin: bool,
}

/// A parsed session.
#[derive(Debug, Clone, PartialEq)]
pub struct Session {
    /// The mesh it was made on, when recorded.
    pub mesh: Option<MeshRef>,
    /// The region (with [`Session::region_base`], the faces of the surface it was last placed
    /// on that lie in those base faces).
    pub region: RegionSpec,
    /// A painted region kept as faces of the base mesh (`"base_faces"`): the patch's region is
    /// every face of its surface refined from one of them (see [`crate::patch::place_region`]).
    pub region_base: Option<Vec<u32>>,
    /// Constraint strokes.
    pub strokes: Vec<StrokeInput>,
    /// Features, in application order.
    pub features: Vec<FeatureSpec>,
    /// The camera the session was seen with, when recorded.
    pub view: Option<View>,
    /// How each stroke was drawn, by stroke index (`None` or missing at the end: not drawn on
    /// the page, e.g. from a file, the CLI or a mirror image). Kept without trailing `None`s
    /// (see [`trim_inputs`]), so equal documents compare equal.
    pub stroke_inputs: Vec<Option<PointerInput>>,
    /// How each feature's editing stroke was drawn, by feature index (the same convention).
    pub feature_inputs: Vec<Option<PointerInput>>,
    /// Name, switch and settings of the patch whose design the fields above hold.
    pub patch: PatchMeta,
    /// The design's other patches, in order (see [`crate::patch`]); the one above sits at
    /// position `active` among them.
    pub others: Vec<Patch>,
    /// The position of the patch above in the design (0-based; the one the page edits).
    pub active: usize,
}

/// A stroke as the pointer drew it: its samples on the canvas and the camera that saw them.
#[derive(Debug, Clone, PartialEq)]
pub struct PointerInput {
    /// The pointer's kind as the browser reported it: "mouse", "pen" or "touch".
    pub device: String,
    /// Per pointer event: x and y in pixels of the canvas's drawing buffer, pressure in [0, 1]
    /// (browsers report 0.5 for a pressed mouse button), milliseconds since the first sample.
    pub samples: Vec<[f64; 4]>,
    /// The orbit camera while drawing (it does not move during a stroke).
    pub view: View,
    /// Vertical field of view, radians.
    pub fov_y: f64,
    /// Size of the canvas's drawing buffer in pixels.
    pub viewport: [f64; 2],
}

impl PointerInput {
    fn to_value(&self) -> Value {
        json!({"device": self.device, "samples": self.samples, "view": self.view.to_value(),
               "fov_y": self.fov_y, "viewport": self.viewport})
    }

    fn from_value(v: &Value, what: &str) -> Result<Self, String> {
        let bad = |m: &str| format!("{what}: input {m}");
        let device = match v.get("device").and_then(Value::as_str) {
            Some(d @ ("mouse" | "pen" | "touch")) => d.to_string(),
            _ => return Err(bad("device must be \"mouse\", \"pen\" or \"touch\"")),
        };
        let list = v
            .get("samples")
            .and_then(Value::as_array)
            .ok_or_else(|| bad("samples must be an array"))?;
        if list.len() > MAX_POINTS {
            return Err(bad("has too many samples"));
        }
        let samples = list
            .iter()
            .map(|s| {
                let a = s.as_array().filter(|a| a.len() == 4)?;
                let mut out = [0.0; 4];
                for (o, x) in out.iter_mut().zip(a) {
                    *o = x.as_f64().filter(|x| in_range(*x))?;
                }
                (0.0..=1.0).contains(&out[2]).then_some(out)
            })
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| bad("samples must be [x, y, pressure in [0, 1], t], all finite"))?;
        let view = View::from_value(v.get("view").unwrap_or(&Value::Null))
            .map_err(|e| format!("{what}: input {e}"))?;
        let fov_y = v
            .get("fov_y")
            .and_then(Value::as_f64)
            .filter(|f| *f > 0.0 && *f < std::f64::consts::PI)
            .ok_or_else(|| bad("fov_y must be an angle in (0, pi)"))?;
        let viewport = pair(v.get("viewport"), [0.0, 0.0], &bad("viewport"))?;
        if !(viewport[0] > 0.0 && viewport[1] > 0.0) {
            return Err(bad("viewport must be positive"));
        }
        Ok(Self {
            device,
            samples,
            view,
            fov_y,
            viewport,
        })
    }
}

impl View {
    fn to_value(self) -> Value {
        json!({"yaw": self.yaw, "pitch": self.pitch, "distance": self.distance, "target": self.target})
    }

    fn from_value(w: &Value) -> Result<Self, String> {
        let num = |k: &str| w.get(k).and_then(Value::as_f64).filter(|x| in_range(*x));
        let bad = || {
            format!(
                "view must hold yaw, pitch, distance and target, numbers of at most \
                 {MAX_MAGNITUDE:e} in size (distance above 0)"
            )
        };
        let distance = num("distance").filter(|d| *d > 0.0).ok_or_else(bad)?;
        Ok(View {
            yaw: num("yaw").ok_or_else(bad)?,
            pitch: num("pitch").ok_or_else(bad)?.clamp(-1.55, 1.55),
            distance,
            target: w.get("target").and_then(point).ok_or_else(bad)?,
        })
    }
}

/// Drops trailing `None`s: the canonical form of a list of drawing records.
pub fn trim_inputs(mut v: Vec<Option<PointerInput>>) -> Vec<Option<PointerInput>> {
    while v.last().is_some_and(Option::is_none) {
        v.pop();
    }
    v
}

/// The optional "input" of a stroke or feature object.
fn input(o: &Value, what: &str) -> Result<Option<PointerInput>, String> {
    match o.get("input") {
        None | Some(Value::Null) => Ok(None),
        Some(v) => PointerInput::from_value(v, what).map(Some),
    }
}

/// An orbit camera's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// Rotation around +Y, radians.
    pub yaw: f64,
    /// Elevation, radians.
    pub pitch: f64,
    /// Eye distance from the target.
    pub distance: f64,
    /// Point looked at.
    pub target: [f64; 3],
}

impl Default for Session {
    fn default() -> Self {
        Self {
            mesh: None,
            region: RegionSpec::All,
            region_base: None,
            strokes: Vec::new(),
            features: Vec::new(),
            view: None,
            stroke_inputs: Vec::new(),
            feature_inputs: Vec::new(),
            patch: PatchMeta::default(),
            others: Vec::new(),
            active: 0,
        }
    }
}

/// A region spec as the session writes it.
fn region_value(r: &RegionSpec) -> Value {
    match r {
        RegionSpec::All => json!("all"),
        RegionSpec::Geodesic { seed, radius } => {
            json!({"seed": seed, "geodesic_radius": radius})
        }
        RegionSpec::Rings { seed, rings } => json!({"seed": seed, "rings": rings}),
        RegionSpec::Faces(f) => json!({ "faces": f }),
    }
}

fn point(v: &Value) -> Option<[f64; 3]> {
    let a = v.as_array()?;
    if a.len() != 3 {
        return None;
    }
    let p = [a[0].as_f64()?, a[1].as_f64()?, a[2].as_f64()?];
    p.iter().all(|x| in_range(*x)).then_some(p)
}

fn points(v: Option<&Value>, what: &str) -> Result<Vec<[f64; 3]>, String> {
    let list = v
        .and_then(Value::as_array)
        .ok_or(format!("{what} needs an array of [x, y, z] points"))?;
    if list.len() > MAX_POINTS {
        return Err(format!("{what} has more than {MAX_POINTS} points"));
    }
    list.iter()
        .map(point)
        .collect::<Option<Vec<_>>>()
        .ok_or(format!(
            "{what}: points must be [x, y, z] numbers of at most {MAX_MAGNITUDE:e} in size"
        ))
}

fn pair(v: Option<&Value>, default: [f64; 2], what: &str) -> Result<[f64; 2], String> {
    let Some(v) = v else {
        return Ok(default);
    };
    let a = v
        .as_array()
        .filter(|a| a.len() == 2)
        .ok_or(format!("{what} must be [a, b]"))?;
    match (a[0].as_f64(), a[1].as_f64()) {
        (Some(x), Some(y)) if in_range(x) && in_range(y) => Ok([x, y]),
        _ => Err(format!(
            "{what} must be two numbers of at most {MAX_MAGNITUDE:e} in size"
        )),
    }
}

/// A list of face indices (`region.<key>`).
fn face_list(faces: &Value, key: &str) -> Result<Vec<u32>, String> {
    let list = faces
        .as_array()
        .ok_or(format!("region.{key} must be an array"))?;
    if list.len() > MAX_FACES {
        return Err(format!("region.{key} is too long"));
    }
    list.iter()
        .map(|f| {
            f.as_u64()
                .filter(|&x| x <= u32::MAX as u64)
                .map(|x| x as u32)
        })
        .collect::<Option<Vec<u32>>>()
        .ok_or(format!("region.{key} must hold face indices"))
}

/// The region, and its base faces when it is given as `"base_faces"`.
fn region(v: Option<&Value>) -> Result<(RegionSpec, Option<Vec<u32>>), String> {
    if let Some(b) = v.and_then(|r| r.get("base_faces")) {
        let faces = face_list(b, "base_faces")?;
        return Ok((RegionSpec::Faces(faces.clone()), Some(faces)));
    }
    Ok((region_spec(v)?, None))
}

fn region_spec(v: Option<&Value>) -> Result<RegionSpec, String> {
    Ok(match v {
        None => RegionSpec::All,
        Some(Value::String(s)) if s == "all" => RegionSpec::All,
        Some(r @ Value::Object(o)) => {
            if let Some(faces) = o.get("faces") {
                RegionSpec::Faces(face_list(faces, "faces")?)
            } else {
                let seed = point(r.get("seed").ok_or("region needs \"seed\", or \"faces\"")?)
                    .ok_or("region.seed must be [x, y, z]")?;
                if let Some(radius) = r.get("geodesic_radius") {
                    RegionSpec::Geodesic {
                        seed,
                        radius: radius
                            .as_f64()
                            .filter(|x| in_range(*x))
                            .ok_or("geodesic_radius must be a number of at most 1e30")?,
                    }
                } else if let Some(rings) = r.get("rings") {
                    let rings = rings
                        .as_u64()
                        .filter(|&n| n <= 100_000)
                        .ok_or("rings must be a count")?;
                    RegionSpec::Rings {
                        seed,
                        rings: rings as usize,
                    }
                } else {
                    return Err(
                        "region needs \"geodesic_radius\" or \"rings\" with its seed".into(),
                    );
                }
            }
        }
        Some(_) => return Err("region must be \"all\" or an object".into()),
    })
}

fn feature(i: usize, f: &Value) -> Result<FeatureSpec, String> {
    let what = format!("feature {}", i + 1);
    if !f.is_object() {
        return Err(format!("{what} must be an object"));
    }
    let stroke = points(f.get("stroke"), &format!("{what}: stroke"))?;
    let family = match f.get("family").map(|v| v.as_str()) {
        None | Some(Some("auto")) => FamilyChoice::Auto,
        Some(Some("u")) => FamilyChoice::Fixed(Family::U),
        Some(Some("v")) => FamilyChoice::Fixed(Family::V),
        _ => return Err(format!("{what}: family must be \"u\", \"v\" or \"auto\"")),
    };
    let direction = match f.get("direction") {
        None => Direction::Normal,
        Some(Value::String(s)) if s == "normal" => Direction::Normal,
        Some(d) => {
            let p = point(d).ok_or(format!("{what}: direction must be \"normal\" or [x, y, z]"))?;
            if !(p.iter().map(|x| x * x).sum::<f64>() > 0.0) {
                return Err(format!("{what}: direction must not be zero"));
            }
            Direction::Fixed(p)
        }
    };
    let across = match f.get("across") {
        None => Profile::Bump,
        Some(Value::String(s)) => Profile::preset(s).map_err(|e| format!("{what}: {e}"))?,
        Some(Value::Array(a)) => {
            if a.len() > MAX_POINTS {
                return Err(format!("{what}: across curve is too long"));
            }
            let pts = a
                .iter()
                .map(|p| {
                    let q = p.as_array().filter(|q| q.len() == 2)?;
                    Some((q[0].as_f64()?, q[1].as_f64()?))
                })
                .collect::<Option<Vec<_>>>()
                .ok_or(format!("{what}: across curve must be [[t, h], ...]"))?;
            Profile::curve(&pts).map_err(|e| format!("{what}: {e}"))?
        }
        Some(_) => {
            return Err(format!(
                "{what}: across must be a preset name or [[t, h], ...]"
            ))
        }
    };
    let width = match f.get("width") {
        None | Some(Value::Null) => None,
        Some(w) => Some(
            w.as_f64()
                .filter(|w| in_range(*w) && *w > 0.0)
                .ok_or(format!(
                    "{what}: width must be a positive number of at most {MAX_MAGNITUDE:e}"
                ))?,
        ),
    };
    use streamform_solver::feature::{MAX_WIDTH_FACTOR, MAX_WIDTH_PROFILE};
    let width_profile = match f.get("width_profile") {
        None | Some(Value::Null) => Vec::new(),
        Some(w) => {
            let bad = || {
                format!(
                    "{what}: width_profile must be a list of at most {MAX_WIDTH_PROFILE} \
                     numbers in (0, {MAX_WIDTH_FACTOR}]"
                )
            };
            let list = w.as_array().filter(|l| l.len() <= MAX_WIDTH_PROFILE);
            list.ok_or_else(bad)?
                .iter()
                .map(|x| {
                    x.as_f64()
                        .filter(|x| *x > 0.0 && *x <= MAX_WIDTH_FACTOR)
                        .ok_or_else(bad)
                })
                .collect::<Result<Vec<f64>, String>>()?
        }
    };
    let uv_scale = pair(f.get("uv_scale"), [1.0, 1.0], &format!("{what}: uv_scale"))?;
    if !(uv_scale[0] > 0.0 && uv_scale[1] > 0.0) {
        return Err(format!("{what}: uv_scale must be positive"));
    }
    let uv_offset = pair(
        f.get("uv_offset"),
        [0.0, 0.0],
        &format!("{what}: uv_offset"),
    )?;
    let height_scale = match f.get("height_scale") {
        None => 1.0,
        Some(h) => h
            .as_f64()
            .filter(|h| *h > 0.0 && *h <= streamform_solver::feature::MAX_HEIGHT_SCALE)
            .ok_or(format!(
                "{what}: height_scale must be a number in (0, {}]",
                streamform_solver::feature::MAX_HEIGHT_SCALE
            ))?,
    };
    let along = match f.get("along") {
        None | Some(Value::Null) => Vec::new(),
        Some(a) => {
            let pts = a
                .as_array()
                .filter(|l| l.len() <= streamform_solver::feature::MAX_ALONG_POINTS)
                .and_then(|l| {
                    l.iter()
                        .map(|q| {
                            let q = q.as_array().filter(|q| q.len() == 2)?;
                            Some((q[0].as_f64()?, q[1].as_f64()?))
                        })
                        .collect::<Option<Vec<_>>>()
                })
                .ok_or(format!("{what}: along must be [[b, h], ...]"))?;
            streamform_solver::feature::along_curve(&pts)
                .map_err(|e| format!("{what}: along: {e}"))?
        }
    };
    let enabled = match f.get("enabled") {
        None => true,
        Some(b) => b
            .as_bool()
            .ok_or(format!("{what}: enabled must be true or false"))?,
    };
    Ok(FeatureSpec {
        stroke,
        family,
        direction,
        across,
        width,
        width_profile,
        uv_scale,
        uv_offset,
        height_scale,
        along,
        enabled,
    })
}

impl Session {
    /// Parses a session from JSON text.
    /// A byte-order mark before the JSON (some editors write one) is skipped.
    pub fn parse(text: &str) -> Result<Self, String> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let v: Value = serde_json::from_str(text).map_err(|e| format!("not valid JSON: {e}"))?;
        Self::from_value(&v)
    }

    /// Parses a session from a JSON value.
    pub fn from_value(v: &Value) -> Result<Self, String> {
        if !v.is_object() {
            return Err("a session must be a JSON object".into());
        }
        if let Some(ver) = v.get("version") {
            let ver = ver.as_u64().ok_or("version must be a whole number")?;
            if ver > VERSION {
                return Err(format!(
                    "this session is version {ver}; this Streamform reads up to version {VERSION}"
                ));
            }
        }
        if v.get("patches").is_some() {
            return crate::patch::parse_patches(v);
        }
        let mesh = Self::mesh_ref(v);
        let (region, region_base) = region(v.get("region"))?;
        let list = match v.get("strokes") {
            None => &Vec::new(),
            Some(s) => s.as_array().ok_or("\"strokes\" must be an array")?,
        };
        if list.len() > MAX_STROKES {
            return Err(format!("more than {MAX_STROKES} strokes"));
        }
        let mut strokes = Vec::with_capacity(list.len());
        let mut stroke_inputs = Vec::with_capacity(list.len());
        for (i, s) in list.iter().enumerate() {
            let family = match s.get("family").and_then(Value::as_str) {
                Some("u") => Family::U,
                Some("v") => Family::V,
                _ => return Err(format!("stroke {}: family must be \"u\" or \"v\"", i + 1)),
            };
            let points = points(s.get("points"), &format!("stroke {}", i + 1))?;
            strokes.push(StrokeInput { family, points });
            stroke_inputs.push(input(s, &format!("stroke {}", i + 1))?);
        }
        let flist = match v.get("features") {
            None => &Vec::new(),
            Some(s) => s.as_array().ok_or("\"features\" must be an array")?,
        };
        if flist.len() > MAX_STROKES {
            return Err(format!("more than {MAX_STROKES} features"));
        }
        let features = flist
            .iter()
            .enumerate()
            .map(|(i, f)| feature(i, f))
            .collect::<Result<Vec<_>, _>>()?;
        let feature_inputs = flist
            .iter()
            .enumerate()
            .map(|(i, f)| input(f, &format!("feature {}", i + 1)))
            .collect::<Result<Vec<_>, _>>()?;
        let view = Self::view_of(v)?;
        Ok(Self {
            mesh,
            region,
            region_base,
            strokes,
            features,
            view,
            stroke_inputs: trim_inputs(stroke_inputs),
            feature_inputs: trim_inputs(feature_inputs),
            ..Self::default()
        })
    }

    /// The mesh reference of a session object (shared with version 2's reader).
    pub(crate) fn mesh_ref(v: &Value) -> Option<MeshRef> {
        let m = v.get("mesh").filter(|m| !m.is_null())?;
        let s = |k: &str| {
            m.get(k)
                .and_then(Value::as_str)
                .unwrap_or("")
                .chars()
                .take(200)
                .collect::<String>()
        };
        Some(MeshRef {
            name: s("name"),
            hash: s("hash"),
            builtin: m.get("builtin").and_then(Value::as_bool).unwrap_or(false),
        })
    }

    /// The view of a session object (shared with version 2's reader).
    pub(crate) fn view_of(v: &Value) -> Result<Option<View>, String> {
        match v.get("view") {
            None | Some(Value::Null) => Ok(None),
            Some(w) => Ok(Some(View::from_value(w)?)),
        }
    }

    /// The session as JSON (the format [`Session::parse`] reads): version 1 for a plain
    /// one-patch design, else version 2 with its `"patches"`.
    pub fn to_value(&self) -> Value {
        if !self.others.is_empty() || self.patch != PatchMeta::default() {
            return crate::patch::write_patches(self);
        }
        self.design_value()
    }

    /// The design fields (region, strokes, features) as a version-1 session object.
    pub(crate) fn design_value(&self) -> Value {
        let region = match (&self.region_base, &self.region) {
            (Some(b), _) => json!({ "base_faces": b }),
            (None, r) => region_value(r),
        };
        let with_input = |mut o: Value, i: Option<&Option<PointerInput>>| {
            if let Some(Some(p)) = i {
                o["input"] = p.to_value();
            }
            o
        };
        let strokes: Vec<Value> = self
            .strokes
            .iter()
            .enumerate()
            .map(|(i, s)| {
                with_input(
                    json!({"family": s.family.name(), "points": s.points}),
                    self.stroke_inputs.get(i),
                )
            })
            .collect();
        let features: Vec<Value> = self
            .features
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let mut o = Map::new();
                o.insert("stroke".into(), json!(f.stroke));
                o.insert(
                    "family".into(),
                    json!(match f.family {
                        FamilyChoice::Auto => "auto",
                        FamilyChoice::Fixed(fam) => fam.name(),
                    }),
                );
                o.insert(
                    "direction".into(),
                    match f.direction {
                        Direction::Normal => json!("normal"),
                        Direction::Fixed(d) => json!(d),
                    },
                );
                o.insert(
                    "across".into(),
                    match &f.across {
                        Profile::Curve(p) => {
                            json!(p.iter().map(|q| [q.0, q.1]).collect::<Vec<_>>())
                        }
                        other => json!(other.name()),
                    },
                );
                if let Some(w) = f.width {
                    o.insert("width".into(), json!(w));
                }
                if !f.width_profile.is_empty() {
                    o.insert("width_profile".into(), json!(f.width_profile));
                }
                o.insert("uv_scale".into(), json!(f.uv_scale));
                o.insert("uv_offset".into(), json!(f.uv_offset));
                if f.height_scale != 1.0 {
                    o.insert("height_scale".into(), json!(f.height_scale));
                }
                if !f.along.is_empty() {
                    o.insert(
                        "along".into(),
                        json!(f.along.iter().map(|q| [q.0, q.1]).collect::<Vec<_>>()),
                    );
                }
                o.insert("enabled".into(), json!(f.enabled));
                with_input(Value::Object(o), self.feature_inputs.get(i))
            })
            .collect();
        let mut v = json!({
            "app": "streamform", "version": 1, "region": region,
            "strokes": strokes, "features": features,
        });
        if let Some(m) = &self.mesh {
            v["mesh"] = json!({"name": m.name, "hash": m.hash, "builtin": m.builtin});
        }
        if let Some(w) = self.view {
            v["view"] = w.to_value();
        }
        v
    }
}

/// A content hash of a mesh (FNV-1a 64 over its positions' bits and faces), as 16 hex digits:
/// share links use it to ask for the right file.
pub fn mesh_hash(mesh: &streamform_solver::TriMesh) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for p in mesh.positions() {
        for x in p {
            eat(&x.to_bits().to_le_bytes());
        }
    }
    for f in mesh.faces() {
        for i in f {
            eat(&i.to_le_bytes());
        }
    }
    format!("{h:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sessions_round_trip() {
        let text = r#"{"region": {"seed": [0, 1, 2], "geodesic_radius": 0.5},
            "strokes": [{"family": "u", "points": [[0,0,0],[1,0,0]]}],
            "features": [{"stroke": [[0,0,0],[0.5,0,0.1],[1,0,0]], "across": [[-1,0],[0,2],[1,0]],
                          "family": "v", "direction": [0,0,2], "width": 0.1,
                          "uv_scale": [1, 2], "uv_offset": [0, 0.5], "height_scale": 2.5, "enabled": false,
                          "width_profile": [0.5, 1.25, 1], "along": [[0.5, 2], [-0.5, 4]]},
                         {"stroke": [[0,0,0],[1,0,0]], "across": "ridge"}],
            "view": {"yaw": 0.5, "pitch": 0.2, "distance": 3, "target": [0, 0.5, 0]}}"#;
        let s = Session::parse(text).expect("parses");
        assert_eq!(s.features.len(), 2);
        assert_eq!(s.features[0].across.eval(0.0), 1.0, "normalized");
        assert!(!s.features[0].enabled);
        assert_eq!(s.features[1].family, FamilyChoice::Auto);
        assert_eq!(
            (s.features[0].height_scale, s.features[1].height_scale),
            (2.5, 1.0)
        );
        assert_eq!(s.features[0].width_profile, vec![0.5, 1.25, 1.0]);
        assert!(s.features[1].width_profile.is_empty());
        assert_eq!(
            s.features[0].along,
            vec![(-1.0, 0.0), (-0.5, 1.0), (0.5, 0.5), (1.0, 0.0)],
            "sorted and normalized"
        );
        assert!(s.features[1].along.is_empty());
        assert_eq!(s.view.map(|w| w.distance), Some(3.0));
        let again = Session::parse(&s.to_value().to_string()).expect("round trip");
        assert_eq!(again, s);
        // Coordinates survive JSON bit for bit (replays and undo depend on it).
        let x = 1.1898684864758837_f64;
        let t = Session {
            strokes: vec![StrokeInput {
                family: Family::V,
                points: vec![[x, x.next_up(), -x / 3.0], [0.1 + 0.2, 1e-300, 5e-324]],
            }],
            ..Session::default()
        };
        let back = Session::parse(&t.to_value().to_string()).expect("parses");
        assert_eq!(back.strokes[0].points, t.strokes[0].points);
    }

    #[test]
    fn drawing_records_round_trip_and_hostile_ones_are_refused() {
        let input = r#"{"device": "pen", "samples": [[10, 20, 0.3, 0], [12.5, 21, 0.9, 16.7]],
            "view": {"yaw": 0.5, "pitch": 0.2, "distance": 3, "target": [0, 0.5, 0]},
            "fov_y": 0.7, "viewport": [800, 600]}"#;
        let text = format!(
            r#"{{"strokes": [{{"family": "u", "points": [[0,0,0],[1,0,0]], "input": {input}}},
                            {{"family": "v", "points": [[0,0,0],[0,1,0]]}}],
                "features": [{{"stroke": [[0,0,0],[1,0,0]], "input": {input}}}]}}"#
        );
        let s = Session::parse(&text).expect("parses");
        let rec = s.stroke_inputs[0].as_ref().expect("recorded");
        assert_eq!(rec.device, "pen");
        assert_eq!(rec.samples[1], [12.5, 21.0, 0.9, 16.7]);
        assert_eq!(rec.viewport, [800.0, 600.0]);
        assert_eq!(
            s.stroke_inputs.len(),
            1,
            "trailing strokes without a record are not listed"
        );
        assert_eq!(s.feature_inputs[0].as_ref(), Some(rec));
        assert_eq!(Session::parse(&s.to_value().to_string()).expect("again"), s);
        let bad = |field: &str, value: &str| {
            let mut v: Value = serde_json::from_str(input).expect("JSON");
            v[field] = serde_json::from_str(value).expect("JSON");
            let text = format!(
                r#"{{"strokes": [{{"family": "u", "points": [[0,0,0],[1,0,0]], "input": {v}}}]}}"#
            );
            Session::parse(&text).expect_err(value)
        };
        assert!(bad("device", "\"stylus\"").contains("device"));
        assert!(bad("samples", "[[1, 2, 3]]").contains("samples"));
        assert!(bad("samples", "[[1, 2, 1.5, 0]]").contains("pressure"));
        assert!(bad("samples", "5").contains("samples"));
        assert!(bad("fov_y", "4").contains("fov_y"));
        assert!(bad("viewport", "[0, 600]").contains("viewport"));
        assert!(bad("view", "{\"yaw\": 1}").contains("view"));
    }

    #[test]
    fn bad_sessions_say_what_is_wrong() {
        let cases = [
            ("[]", "object"),
            ("{\"version\": 9}", "version 9"),
            (
                "{\"strokes\": [{\"family\": \"w\", \"points\": []}]}",
                "family",
            ),
            (
                "{\"strokes\": [{\"family\": \"u\", \"points\": [[0,0]]}]}",
                "points",
            ),
            (
                "{\"features\": [{\"stroke\": [[0,0,0]], \"across\": \"zig\"}]}",
                "unknown profile",
            ),
            (
                "{\"features\": [{\"stroke\": [[0,0,0]], \"width\": -1}]}",
                "width",
            ),
            (
                "{\"features\": [{\"stroke\": [[0,0,0]], \"uv_scale\": [0, 1]}]}",
                "uv_scale",
            ),
            (
                "{\"features\": [{\"stroke\": [[0,0,0]], \"height_scale\": -1}]}",
                "height_scale",
            ),
            (
                "{\"features\": [{\"stroke\": [[0,0,0]], \"width_profile\": [1, 0]}]}",
                "width_profile",
            ),
            (
                "{\"features\": [{\"stroke\": [[0,0,0]], \"width_profile\": 2}]}",
                "width_profile",
            ),
            (
                "{\"features\": [{\"stroke\": [[0,0,0]], \"along\": [[0, 0]]}]}",
                "along",
            ),
            (
                "{\"features\": [{\"stroke\": [[0,0,0]], \"along\": [[0, 1, 2]]}]}",
                "along",
            ),
            (
                "{\"features\": [{\"stroke\": [[0,0,0]], \"direction\": [0,0,0]}]}",
                "zero",
            ),
            ("{\"region\": {\"seed\": [0,0,0]}}", "geodesic_radius"),
            ("{\"region\": 5}", "region"),
            ("{\"view\": {\"yaw\": 1}}", "view"),
            (
                "{\"view\": {\"yaw\": 0, \"pitch\": 0, \"distance\": 1, \"target\": [1e39, 0, 0]}}",
                "view",
            ),
            (
                "{\"view\": {\"yaw\": 1e308, \"pitch\": 0, \"distance\": 1, \"target\": [0, 0, 0]}}",
                "view",
            ),
            (
                "{\"view\": {\"yaw\": 0, \"pitch\": 0, \"distance\": 1e308, \"target\": [0, 0, 0]}}",
                "view",
            ),
            ("{\"strokes\": [{\"family\": \"u\", \"points\": [[1e31, 0, 0]]}]}", "1e30"),
            ("{\"features\": [{\"stroke\": [[0,0,0]], \"width\": 1e300}]}", "width"),
            ("{\"features\": [{\"stroke\": [[0,0,0]], \"uv_offset\": [1e40, 0]}]}", "uv_offset"),
            ("{\"features\": [{\"stroke\": [[0,0,0]], \"uv_scale\": [1e40, 1]}]}", "uv_scale"),
            ("not json", "JSON"),
        ];
        for (text, want) in cases {
            let e = Session::parse(text).expect_err(text);
            assert!(e.contains(want), "{text}: {e}");
        }
    }

    #[test]
    fn a_byte_order_mark_is_skipped() {
        let s = Session::parse("\u{feff}{\"region\": \"all\"}").expect("parses");
        assert_eq!(s.region, RegionSpec::All);
        // Only one, and only in front.
        assert!(Session::parse("{\"region\": \"all\"}\u{feff}").is_err());
    }

    #[test]
    fn the_hash_sees_any_change() {
        let a = streamform_solver::geometry::unit_grid(3, 0.0);
        let mut b = a.clone();
        b.positions_mut()[5][2] = 1e-12;
        assert_ne!(mesh_hash(&a), mesh_hash(&b));
        assert_eq!(mesh_hash(&a), mesh_hash(&a.clone()));
    }
}
