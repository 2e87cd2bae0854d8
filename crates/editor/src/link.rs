//! Short share links (`#z=`): a design in a compact binary form, base64url-coded. The older
//! `#s=` links (base64url of raw-deflated session JSON) still open as before; this form leaves
//! out how strokes were drawn (pointer recordings stay in saved files) and codes the rest so that
//! a design of a few strokes and features fits in a link of under 2,000 characters (the demo
//! design of three strokes and two features: about 900).
//!
//! **Exactness.** Surface samples are coded on a grid of the model's size: multiples of a power
//! of two, [`grid_step`] (1/2^16 to 1/2^15 of the model's diagonal). The editor snaps the samples
//! of each stroke and feature it commits onto that grid ([`snap_points`]), so the page, the saved
//! file and the link hold the same numbers, to the bit. A list of points that is not on the grid
//! (a design from an older version or a file) is coded as full f64s: a link never changes a
//! design, it is only longer then. Other numbers (widths, offsets, the view) are coded as
//! 0, 1, f32 or f64, whichever holds them exactly.
//!
//! ```text
//! bytes   = PACKED(=1) raw_deflate(link)                       // base64url after "#z="
//! link    = FORMAT(=1) step_exponent:zigzag  flags(1: mesh, 2: view)  [mesh] [view]
//!           active:varint  patch_count:varint  patch*
//! mesh    = name:str  hash:str  builtin:u8          view = yaw pitch distance target.xyz (num)
//! patch   = name:str  flags(1: enabled, 2: curl reduction)  region  strokes  features
//! region  = 0 (all) | 1 seed:num*3 radius:num | 2 seed:num*3 rings:varint | 3 n (face deltas)*n
//!           | 4 n (face deltas)*n (faces of the base mesh: the session's "base_faces")
//! strokes = n (family:u8 points)*n
//! feature = points family:u8(0 auto, 1 u, 2 v) direction(0 normal | 1 num*3)
//!           across(0..4 preset | 5 n (t h)*n) width(num or none) n width_profile:num*n
//!           uv_scale:num*2 uv_offset:num*2 height_scale:num n along:(b h)*n enabled:u8
//! points  = n mode(0: f64 each | 1: on the grid: second differences of the grid indices)
//! num     = tag(0: 0.0, 1: 1.0, 2: f32, 3: f64, 4: none) bytes
//! ```
//! Decoding rebuilds the session's JSON value and reads it with [`Session::from_value`], so a
//! link's values are checked exactly as a file's are; the binary layer checks every count
//! against the bytes left before it allocates.

use serde_json::{json, Map, Value};
use streamform_solver::feature::{Direction, FamilyChoice, FeatureSpec, Profile};
use streamform_solver::region::RegionSpec;
use streamform_solver::stroke::Family;

use crate::session::Session;

/// The fragment prefix of a short link (after `#`).
pub const PREFIX: &str = "z=";
/// The binary form's version.
const FORMAT: u8 = 1;
/// The first byte of a link's bytes: the binary form, raw-deflated, follows.
const PACKED: u8 = 1;
/// The most bytes a link's binary form may inflate to.
pub const MAX_BODY: usize = 16 << 20;
/// Grid steps are between diagonal / 2^GRID_BITS and twice that.
pub const GRID_BITS: i32 = 16;
/// Grid exponents a link may hold (2^-900 .. 2^100: products stay normal and exact).
const MIN_EXP: i64 = -900;
const MAX_EXP: i64 = 100;
/// Grid indices above this are not exact in f64 (2^53).
const MAX_INDEX: i64 = 1 << 53;
/// The longest link text read (characters after the prefix).
pub const MAX_TEXT: usize = 8 << 20;

/// The grid step of a model of this bounding-box diagonal: a power of two, between diagonal /
/// 2^[`GRID_BITS`] and twice that. `None` for a diagonal that is not positive and finite.
pub fn grid_step(diagonal: f64) -> Option<f64> {
    if !(diagonal.is_finite() && diagonal > 0.0) {
        return None;
    }
    let e = (libm::log2(diagonal).ceil() as i64 - GRID_BITS as i64).clamp(MIN_EXP, MAX_EXP);
    Some(pow2(e))
}

/// 2^e for e in [MIN_EXP, MAX_EXP], exactly.
fn pow2(e: i64) -> f64 {
    f64::from_bits(((e + 1023) as u64) << 52)
}

/// The exponent of a power-of-two step (as made by [`grid_step`]).
fn exponent(step: f64) -> i64 {
    ((step.to_bits() >> 52) & 0x7ff) as i64 - 1023
}

/// `x` moved to the nearest multiple of `step` (the same value when it is too large to move).
pub fn snap(x: f64, step: f64) -> f64 {
    let k = x / step;
    if !k.is_finite() || k.abs() >= MAX_INDEX as f64 {
        return x;
    }
    k.round() * step
}

/// Every coordinate of `points` snapped onto the grid of `step` (see the module's text).
pub fn snap_points(points: &mut [[f64; 3]], step: f64) {
    for p in points {
        for x in p {
            *x = snap(*x, step);
        }
    }
}

/// The grid index of `x` when it lies exactly on the grid.
fn index(x: f64, step: f64) -> Option<i64> {
    let k = x / step;
    (k.is_finite() && k.fract() == 0.0 && k.abs() <= MAX_INDEX as f64 && k * step == x)
        .then_some(k as i64)
}

// ---------------------------------------------------------------- writing

struct Writer {
    out: Vec<u8>,
    step: f64,
}

impl Writer {
    fn u8(&mut self, b: u8) {
        self.out.push(b);
    }

    fn varint(&mut self, mut n: u64) {
        while n >= 0x80 {
            self.out.push((n as u8 & 0x7f) | 0x80);
            n >>= 7;
        }
        self.out.push(n as u8);
    }

    fn zigzag(&mut self, n: i64) {
        self.varint(((n << 1) ^ (n >> 63)) as u64);
    }

    fn str(&mut self, s: &str) {
        self.varint(s.len() as u64);
        self.out.extend_from_slice(s.as_bytes());
    }

    fn num(&mut self, x: f64) {
        if x.to_bits() == 0 {
            self.u8(0);
        } else if x == 1.0 {
            self.u8(1);
        } else if (x as f32) as f64 == x {
            self.u8(2);
            self.out.extend_from_slice(&(x as f32).to_le_bytes());
        } else {
            self.u8(3);
            self.out.extend_from_slice(&x.to_le_bytes());
        }
    }

    fn pairs(&mut self, list: &[(f64, f64)]) {
        self.varint(list.len() as u64);
        for &(a, b) in list {
            self.num(a);
            self.num(b);
        }
    }

    fn points(&mut self, pts: &[[f64; 3]]) {
        self.varint(pts.len() as u64);
        let grid: Option<Vec<[i64; 3]>> = pts
            .iter()
            .map(|p| {
                Some([
                    index(p[0], self.step)?,
                    index(p[1], self.step)?,
                    index(p[2], self.step)?,
                ])
            })
            .collect();
        let Some(q) = grid else {
            self.u8(0);
            for p in pts {
                for x in p {
                    self.out.extend_from_slice(&x.to_le_bytes());
                }
            }
            return;
        };
        self.u8(1);
        for i in 0..q.len() {
            for k in 0..3 {
                let predicted = match i {
                    0 => 0,
                    1 => q[0][k],
                    _ => 2 * q[i - 1][k] - q[i - 2][k],
                };
                self.zigzag(q[i][k] - predicted);
            }
        }
    }

    fn region(&mut self, r: &RegionSpec) {
        match r {
            RegionSpec::All => self.u8(0),
            RegionSpec::Geodesic { seed, radius } => {
                self.u8(1);
                seed.iter().for_each(|x| self.num(*x));
                self.num(*radius);
            }
            RegionSpec::Rings { seed, rings } => {
                self.u8(2);
                seed.iter().for_each(|x| self.num(*x));
                self.varint(*rings as u64);
            }
            RegionSpec::Faces(f) => self.faces(3, f),
        }
    }

    /// A list of faces as region kind `kind`, each as its difference from the one before.
    fn faces(&mut self, kind: u8, f: &[u32]) {
        self.u8(kind);
        self.varint(f.len() as u64);
        let mut last = 0i64;
        for &i in f {
            self.zigzag(i as i64 - last);
            last = i as i64;
        }
    }

    fn feature(&mut self, f: &FeatureSpec) {
        self.points(&f.stroke);
        self.u8(match f.family {
            FamilyChoice::Auto => 0,
            FamilyChoice::Fixed(Family::U) => 1,
            FamilyChoice::Fixed(Family::V) => 2,
        });
        match f.direction {
            Direction::Normal => self.u8(0),
            Direction::Fixed(d) => {
                self.u8(1);
                d.iter().for_each(|x| self.num(*x));
            }
        }
        match &f.across {
            Profile::Curve(p) => {
                self.u8(5);
                self.pairs(p);
            }
            other => {
                let at = Profile::PRESETS.iter().position(|n| *n == other.name());
                self.u8(at.unwrap_or(0) as u8);
            }
        }
        match f.width {
            Some(w) => self.num(w),
            None => self.u8(4),
        }
        self.varint(f.width_profile.len() as u64);
        f.width_profile.iter().for_each(|x| self.num(*x));
        f.uv_scale.iter().for_each(|x| self.num(*x));
        f.uv_offset.iter().for_each(|x| self.num(*x));
        self.num(f.height_scale);
        self.pairs(&f.along);
        self.u8(f.enabled as u8);
    }
}

/// The binary form of a session (its drawing records left out), with surface samples on the
/// grid of `step` (see [`grid_step`]) coded compactly.
pub fn encode(s: &Session, step: f64) -> Vec<u8> {
    let step = if step > 0.0 && step.is_finite() && step.to_bits() & ((1 << 52) - 1) == 0 {
        step.clamp(pow2(MIN_EXP), pow2(MAX_EXP))
    } else {
        1.0
    };
    let mut w = Writer {
        out: Vec::new(),
        step,
    };
    w.u8(FORMAT);
    w.zigzag(exponent(step));
    w.u8(s.mesh.is_some() as u8 | (s.view.is_some() as u8) << 1);
    if let Some(m) = &s.mesh {
        w.str(&m.name);
        w.str(&m.hash);
        w.u8(m.builtin as u8);
    }
    if let Some(v) = &s.view {
        for x in [
            v.yaw,
            v.pitch,
            v.distance,
            v.target[0],
            v.target[1],
            v.target[2],
        ] {
            w.num(x);
        }
    }
    w.varint(s.active as u64);
    let list = s.patch_list();
    w.varint(list.len() as u64);
    for p in &list {
        w.str(&p.meta.name);
        w.u8(p.meta.enabled as u8 | (p.meta.curl_reduction as u8) << 1);
        match &p.design.region_base {
            Some(b) => w.faces(4, b),
            None => w.region(&p.design.region),
        }
        w.varint(p.design.strokes.len() as u64);
        for st in &p.design.strokes {
            w.u8(matches!(st.family, Family::V) as u8);
            w.points(&st.points);
        }
        w.varint(p.design.features.len() as u64);
        for f in &p.design.features {
            w.feature(f);
        }
    }
    w.out
}

/// The bytes of a short link: [`PACKED`], then the raw deflate of [`encode`]'s form (the small
/// second differences of the samples take a few bits each there).
pub fn pack(s: &Session, step: f64) -> Vec<u8> {
    let mut out = vec![PACKED];
    out.extend(miniz_oxide::deflate::compress_to_vec(&encode(s, step), 10));
    out
}

/// A session's short link text (what follows `#`): [`PREFIX`] and the base64url of [`pack`].
pub fn link_text(s: &Session, step: f64) -> String {
    format!("{PREFIX}{}", base64url(&pack(s, step)))
}

// ---------------------------------------------------------------- reading

const DAMAGED: &str = "it is cut short or damaged (the part after #z= does not read back)";

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
    step: f64,
}

impl Reader<'_> {
    fn left(&self) -> usize {
        self.bytes.len() - self.at
    }

    fn u8(&mut self) -> Result<u8, String> {
        let b = *self.bytes.get(self.at).ok_or(DAMAGED)?;
        self.at += 1;
        Ok(b)
    }

    fn take(&mut self, n: usize) -> Result<&[u8], String> {
        if self.left() < n {
            return Err(DAMAGED.into());
        }
        self.at += n;
        Ok(&self.bytes[self.at - n..self.at])
    }

    fn varint(&mut self) -> Result<u64, String> {
        let mut n = 0u64;
        for shift in (0..64).step_by(7) {
            let b = self.u8()?;
            n |= ((b & 0x7f) as u64) << shift;
            if b & 0x80 == 0 {
                return Ok(n);
            }
        }
        Err(DAMAGED.into())
    }

    fn zigzag(&mut self) -> Result<i64, String> {
        let n = self.varint()?;
        Ok((n >> 1) as i64 ^ -((n & 1) as i64))
    }

    /// A count of items of at least `min_bytes` each, checked against the bytes left.
    fn count(&mut self, min_bytes: usize) -> Result<usize, String> {
        let n = self.varint()?;
        if n > (self.left() / min_bytes.max(1)) as u64 {
            return Err(DAMAGED.into());
        }
        Ok(n as usize)
    }

    fn str(&mut self) -> Result<String, String> {
        let n = self.count(1)?;
        let b = self.take(n)?;
        String::from_utf8(b.to_vec()).map_err(|_| "its text is damaged (not UTF-8)".to_string())
    }

    fn num(&mut self) -> Result<Value, String> {
        Ok(match self.u8()? {
            0 => json!(0.0),
            1 => json!(1.0),
            2 => json!(f32::from_le_bytes(self.take(4)?.try_into().map_err(|_| DAMAGED)?) as f64),
            3 => json!(f64::from_le_bytes(
                self.take(8)?.try_into().map_err(|_| DAMAGED)?
            )),
            4 => Value::Null,
            _ => return Err(DAMAGED.into()),
        })
    }

    fn nums(&mut self, n: usize) -> Result<Value, String> {
        Ok(Value::Array(
            (0..n).map(|_| self.num()).collect::<Result<_, _>>()?,
        ))
    }

    fn pairs(&mut self) -> Result<Value, String> {
        let n = self.count(2)?;
        Ok(Value::Array(
            (0..n).map(|_| self.nums(2)).collect::<Result<_, _>>()?,
        ))
    }

    fn points(&mut self) -> Result<Value, String> {
        let n = self.count(3)?;
        let mut out = Vec::with_capacity(n);
        match self.u8()? {
            0 => {
                for _ in 0..n {
                    let mut p = Vec::with_capacity(3);
                    for _ in 0..3 {
                        let x = f64::from_le_bytes(self.take(8)?.try_into().map_err(|_| DAMAGED)?);
                        p.push(json!(x));
                    }
                    out.push(Value::Array(p));
                }
            }
            1 => {
                let mut q: Vec<[i64; 3]> = Vec::with_capacity(n);
                for i in 0..n {
                    let mut p = [0i64; 3];
                    for (k, pk) in p.iter_mut().enumerate() {
                        let predicted = match i {
                            0 => 0,
                            1 => q[0][k],
                            _ => 2 * q[i - 1][k] - q[i - 2][k],
                        };
                        *pk = predicted
                            .checked_add(self.zigzag()?)
                            .filter(|v| (-MAX_INDEX..=MAX_INDEX).contains(v))
                            .ok_or("a point of it lies outside any model (the link is damaged)")?;
                    }
                    q.push(p);
                    out.push(json!(p.map(|k| k as f64 * self.step)));
                }
            }
            _ => return Err(DAMAGED.into()),
        }
        Ok(Value::Array(out))
    }

    fn region(&mut self) -> Result<Value, String> {
        Ok(match self.u8()? {
            0 => json!("all"),
            1 => json!({"seed": self.nums(3)?, "geodesic_radius": self.num()?}),
            2 => json!({"seed": self.nums(3)?, "rings": self.varint()?}),
            kind @ (3 | 4) => {
                let n = self.count(1)?;
                let mut last = 0i64;
                let mut faces = Vec::with_capacity(n);
                for _ in 0..n {
                    last = last
                        .checked_add(self.zigzag()?)
                        .filter(|f| (0..=u32::MAX as i64).contains(f))
                        .ok_or("its region names faces that no mesh has (the link is damaged)")?;
                    faces.push(json!(last));
                }
                if kind == 3 {
                    json!({ "faces": faces })
                } else {
                    json!({ "base_faces": faces })
                }
            }
            _ => return Err(DAMAGED.into()),
        })
    }

    fn feature(&mut self) -> Result<Value, String> {
        let mut o = Map::new();
        o.insert("stroke".into(), self.points()?);
        let family = match self.u8()? {
            0 => "auto",
            1 => "u",
            2 => "v",
            _ => return Err(DAMAGED.into()),
        };
        o.insert("family".into(), json!(family));
        let direction = match self.u8()? {
            0 => json!("normal"),
            1 => self.nums(3)?,
            _ => return Err(DAMAGED.into()),
        };
        o.insert("direction".into(), direction);
        let across = match self.u8()? {
            5 => self.pairs()?,
            i => json!(Profile::PRESETS.get(i as usize).ok_or(DAMAGED)?),
        };
        o.insert("across".into(), across);
        o.insert("width".into(), self.num()?);
        let n = self.count(1)?;
        o.insert("width_profile".into(), self.nums(n)?);
        o.insert("uv_scale".into(), self.nums(2)?);
        o.insert("uv_offset".into(), self.nums(2)?);
        o.insert("height_scale".into(), self.num()?);
        let along = self.pairs()?;
        if along.as_array().is_some_and(|a| !a.is_empty()) {
            o.insert("along".into(), along);
        }
        o.insert("enabled".into(), self.flag()?);
        Ok(Value::Object(o))
    }

    fn flag(&mut self) -> Result<Value, String> {
        match self.u8()? {
            b @ (0 | 1) => Ok(json!(b == 1)),
            _ => Err(DAMAGED.into()),
        }
    }
}

/// Reads a short link's binary form back into the session's JSON value (version 2), unchecked:
/// [`decode`] checks it.
fn decode_value(bytes: &[u8]) -> Result<Value, String> {
    let mut r = Reader {
        bytes,
        at: 0,
        step: 1.0,
    };
    match r.u8()? {
        FORMAT => {}
        0 => return Err(DAMAGED.into()),
        v => return Err(newer(v)),
    }
    let e = r.zigzag()?;
    if !(MIN_EXP..=MAX_EXP).contains(&e) {
        return Err(DAMAGED.into());
    }
    r.step = pow2(e);
    let flags = r.u8()?;
    if flags > 3 {
        return Err(DAMAGED.into());
    }
    let mut v = json!({"app": "streamform", "version": 2});
    if flags & 1 != 0 {
        let (name, hash) = (r.str()?, r.str()?);
        v["mesh"] = json!({"name": name, "hash": hash, "builtin": r.flag()?});
    }
    if flags & 2 != 0 {
        let a = r.nums(6)?;
        v["view"] = json!({"yaw": a[0], "pitch": a[1], "distance": a[2],
                           "target": [a[3], a[4], a[5]]});
    }
    let active = r.varint()?;
    let n = r.count(4)?;
    if n > crate::patch::MAX_PATCHES {
        return Err(format!(
            "the design has {n} patches; at most {} are read",
            crate::patch::MAX_PATCHES
        ));
    }
    let mut patches = Vec::with_capacity(n);
    for _ in 0..n {
        let name = r.str()?;
        let flags = r.u8()?;
        if flags > 3 {
            return Err(DAMAGED.into());
        }
        let region = r.region()?;
        let ns = r.count(3)?;
        let mut strokes = Vec::with_capacity(ns);
        for _ in 0..ns {
            let family = match r.u8()? {
                0 => "u",
                1 => "v",
                _ => return Err(DAMAGED.into()),
            };
            strokes.push(json!({"family": family, "points": r.points()?}));
        }
        let nf = r.count(16)?;
        let features = (0..nf)
            .map(|_| r.feature())
            .collect::<Result<Vec<_>, _>>()?;
        patches.push(json!({"name": name, "enabled": flags & 1 != 0,
                            "curl_reduction": flags & 2 != 0, "region": region,
                            "strokes": strokes, "features": features}));
    }
    if r.left() != 0 {
        return Err(DAMAGED.into());
    }
    v["active"] = json!(active.saturating_add(1));
    v["patches"] = Value::Array(patches);
    Ok(v)
}

/// Reads a short link's binary form: the session it holds, checked as a session file is.
pub fn decode(bytes: &[u8]) -> Result<Session, String> {
    Session::from_value(&decode_value(bytes)?)
}

/// Reads a short link's bytes ([`pack`]'s form): inflated (at most [`MAX_BODY`] bytes), then
/// [`decode`]d.
pub fn unpack(bytes: &[u8]) -> Result<Session, String> {
    match bytes.first() {
        Some(&PACKED) => {}
        Some(&v) if v > PACKED => return Err(newer(v)),
        _ => return Err(DAMAGED.into()),
    }
    let body =
        miniz_oxide::inflate::decompress_to_vec_with_limit(&bytes[1..], MAX_BODY).map_err(|e| {
            match e.status {
                miniz_oxide::inflate::TINFLStatus::HasMoreOutput => {
                    "the link's session is too large".to_string()
                }
                _ => DAMAGED.to_string(),
            }
        })?;
    decode(&body)
}

/// Reads a short link's text (what follows `#`, starting with [`PREFIX`]).
pub fn parse_link(text: &str) -> Result<Session, String> {
    let body = text
        .strip_prefix(PREFIX)
        .ok_or("it does not hold a design")?;
    if body.len() > MAX_TEXT {
        return Err("the link's session is too large".into());
    }
    unpack(&from_base64url(body)?)
}

fn newer(v: u8) -> String {
    format!("it was made by a newer Streamform (link format {v}; this one reads format {FORMAT})")
}

// ---------------------------------------------------------------- base64url

const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_";

/// Base64url without padding.
pub fn base64url(bytes: &[u8]) -> String {
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for i in 0..=c.len() {
            out.push(ALPHABET[(n >> (18 - 6 * i) & 63) as usize] as char);
        }
    }
    out
}

/// Reads base64url (no padding, as [`base64url`] writes it).
pub fn from_base64url(text: &str) -> Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(text.len() / 4 * 3 + 2);
    let (mut n, mut bits) = (0u32, 0u32);
    for c in text.bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'-' => 62,
            b'_' => 63,
            _ => return Err("the link contains characters that do not belong in it".into()),
        };
        n = n << 6 | v as u32;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((n >> bits) as u8);
            n &= (1 << bits) - 1;
        }
    }
    if bits >= 6 {
        // One character left over: no whole byte.
        return Err(DAMAGED.into());
    }
    Ok(out)
}

#[cfg(test)]
#[path = "link_tests.rs"]
mod tests;
