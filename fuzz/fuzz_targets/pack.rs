//! The `pack` decoders (`streamform_solver::pack::Reader`), which read the messages between the
//! page and its workers (the solve worker, the mesh reader). The first byte picks what is read:
//! the worker's job and reply layouts (as `crates/web/src/worker.rs` writes them: tag, id, then
//! the parts) or one of the packed types alone. Damaged bytes must give a `PackError`, never a
//! panic or a huge allocation; and the format has one encoding per value, so whatever decodes
//! must encode back to exactly the bytes it was read from.
#![no_main]

use libfuzzer_sys::fuzz_target;
use streamform_solver::design::{Design, Quality};
use streamform_solver::feature::{Edited, FeatureSpec, Resolved};
use streamform_solver::pack::{Pack, PackError, Reader, Writer};
use streamform_solver::region::RegionSpec;
use streamform_solver::stroke::{Inserted, StrokeInput};
use streamform_solver::{MeshReport, TriMesh};

const JOB_TAG: u32 = 0x5346_4a33;
const REPLY_TAG: u32 = 0x5346_5232;

/// A solve job: tag, id, region key, the mesh and region when sent, strokes, preview flag,
/// features, refine flag.
struct Job {
    id: u32,
    key: String,
    region: Option<(TriMesh, RegionSpec)>,
    strokes: Vec<StrokeInput>,
    preview: bool,
    features: Vec<FeatureSpec>,
    refine: bool,
}

fn job(r: &mut Reader) -> Result<Job, PackError> {
    if r.get::<u32>()? != JOB_TAG {
        return Err(PackError::Invalid("not a solve job"));
    }
    Ok(Job {
        id: r.get()?,
        key: r.get()?,
        region: r.get()?,
        strokes: r.get()?,
        preview: r.get()?,
        features: r.get()?,
        refine: r.get()?,
    })
}

fn write_job(j: &Job, w: &mut Writer) {
    w.put(&JOB_TAG)
        .put(&j.id)
        .put(&j.key)
        .put(&j.region)
        .put(&j.strokes)
        .put(&j.preview)
        .put(&j.features)
        .put(&j.refine);
}

/// A worker reply: tag, id, then 0 + design, quality and the edited mesh when asked for, 1 + the
/// reason a job was refused, or 2 (send the region).
enum Reply {
    Solved(u32, u32, Box<(Design, Quality, Option<Edited>)>),
    Refused(u32, u32, String),
    NeedsRegion(u32, u32),
}

fn reply(r: &mut Reader) -> Result<Reply, PackError> {
    let (tag, id) = (r.get::<u32>()?, r.get::<u32>()?);
    if tag != REPLY_TAG {
        return Err(PackError::Invalid("not a solve reply"));
    }
    Ok(match r.get::<u8>()? {
        0 => Reply::Solved(tag, id, Box::new((r.get()?, r.get()?, r.get()?))),
        1 => Reply::Refused(tag, id, r.get()?),
        2 => Reply::NeedsRegion(tag, id),
        _ => return Err(PackError::Invalid("reply kind")),
    })
}

fn write_reply(reply: &Reply, w: &mut Writer) {
    match reply {
        Reply::Solved(tag, id, b) => {
            w.put(tag).put(id).put(&0u8).put(&b.0).put(&b.1).put(&b.2);
        }
        Reply::Refused(tag, id, m) => {
            w.put(tag).put(id).put(&1u8).put(m);
        }
        Reply::NeedsRegion(tag, id) => {
            w.put(tag).put(id).put(&2u8);
        }
    }
}

/// Checks that what `write` writes (a value decoded from `bytes`) is a prefix of `bytes`.
fn check_encoding(bytes: &[u8], write: impl FnOnce(&mut Writer)) {
    let mut w = Writer::new();
    write(&mut w);
    let out = w.finish();
    assert!(
        out.len() <= bytes.len() && out == bytes[..out.len()],
        "a decoded value encodes to other bytes than it was read from"
    );
}

fn one<T: Pack>(bytes: &[u8]) {
    if let Ok(v) = Reader::new(bytes).get::<T>() {
        check_encoding(bytes, |w| {
            w.put(&v);
        });
    }
}

fuzz_target!(|data: &[u8]| {
    let Some((&kind, bytes)) = data.split_first() else {
        return;
    };
    match kind % 13 {
        0 => {
            if let Ok(j) = job(&mut Reader::new(bytes)) {
                check_encoding(bytes, |w| write_job(&j, w));
            }
        }
        1 => {
            if let Ok(rep) = reply(&mut Reader::new(bytes)) {
                check_encoding(bytes, |w| write_reply(&rep, w));
            }
        }
        2 => one::<TriMesh>(bytes),
        3 => one::<Design>(bytes),
        4 => one::<Quality>(bytes),
        5 => one::<Edited>(bytes),
        6 => one::<Vec<FeatureSpec>>(bytes),
        7 => one::<RegionSpec>(bytes),
        8 => one::<Vec<StrokeInput>>(bytes),
        9 => one::<Inserted>(bytes),
        10 => one::<Vec<Resolved>>(bytes),
        11 => one::<MeshReport>(bytes),
        _ => one::<Option<(TriMesh, RegionSpec)>>(bytes),
    }
});
