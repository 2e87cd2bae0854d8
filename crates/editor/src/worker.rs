//! Solves in a Web Worker: the page's [`crate::Editor`] sends the strokes of an edit whose design
//! would take longer than a frame, a [`SolveWorker`] in the worker solves them on the same region
//! and sends the design back; the page keeps drawing the last result meanwhile.
//!
//! Messages are [`streamform_solver::pack`] bytes. A job: id, the region's key, the mesh and
//! region spec when the worker may not have them yet, the strokes, and the features to apply to
//! the design. A reply: id, then the design, its quality and the edited mesh (when features were
//! asked for), or the reason the strokes or features were refused, or a request for the region.

use streamform_solver::design::{Design, DesignOptions, DesignSolver, Quality};
use streamform_solver::feature::{self, EditOptions, Edited, FeatureSpec};
use streamform_solver::pack::{PackError, Reader, Writer};
use streamform_solver::region::RegionSpec;
use streamform_solver::stroke::StrokeInput;
use streamform_solver::TriMesh;

/// A solve request.
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    /// Matches the reply to the request.
    pub id: u32,
    /// Names the mesh and region (content hash + region), so the worker keeps its solver.
    pub key: String,
    /// The mesh and region, sent when the worker may not hold `key` yet.
    pub region: Option<(TriMesh, RegionSpec)>,
    /// The strokes to solve for.
    pub strokes: Vec<StrokeInput>,
    /// A live preview of a stroke being drawn (see [`DesignOptions::preview`]).
    pub preview: bool,
    /// The features to apply to the design (none: the design alone; the page sends them for
    /// committed edits, see `streamform_editor::streamlines::Wanted`).
    pub features: Vec<FeatureSpec>,
    /// Apply them with refinement.
    pub refine: bool,
    /// Solve with paper 3.2's curl-reducing scale (off: s = 1).
    pub scale: bool,
}

/// What came of a job.
#[derive(Debug)]
pub enum Outcome {
    /// The design, its quality, and the edited mesh when features were asked for.
    Solved(Box<(Design, Quality, Option<Edited>)>),
    /// The strokes were refused (the message says why).
    Refused(String),
    /// The worker does not hold the job's region: send it again with the region.
    NeedsRegion,
}

const JOB_TAG: u32 = 0x5346_4a34; // "SFJ4"
const REPLY_TAG: u32 = 0x5346_5233; // "SFR3": an edited mesh carries its faces' origins

impl Job {
    /// The job's bytes.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = Writer::new();
        w.put(&JOB_TAG)
            .put(&self.id)
            .put(&self.key)
            .put(&self.region.is_some());
        if let Some((mesh, spec)) = &self.region {
            w.put(mesh).put(spec);
        }
        w.put(&self.strokes)
            .put(&self.preview)
            .put(&self.features)
            .put(&self.refine)
            .put(&self.scale);
        w.finish()
    }

    /// Reads a job.
    pub fn decode(bytes: &[u8]) -> Result<Job, PackError> {
        let mut r = Reader::new(bytes);
        if r.get::<u32>()? != JOB_TAG {
            return Err(PackError::Invalid("not a solve job"));
        }
        let id = r.get()?;
        let key = r.get()?;
        let region = if r.get::<bool>()? {
            Some((r.get()?, r.get()?))
        } else {
            None
        };
        Ok(Job {
            id,
            key,
            region,
            strokes: r.get()?,
            preview: r.get()?,
            features: r.get()?,
            refine: r.get()?,
            scale: r.get()?,
        })
    }
}

/// A reply's bytes.
pub fn encode_reply(id: u32, outcome: &Outcome) -> Vec<u8> {
    match outcome {
        Outcome::Solved(b) => encode_solved(id, &b.0, &b.1, b.2.as_ref()),
        Outcome::Refused(m) => encode_refusal(id, m),
        Outcome::NeedsRegion => {
            let mut w = reply_head(id);
            w.put(&2u8);
            w.finish()
        }
    }
}

fn reply_head(id: u32) -> Writer {
    let mut w = Writer::new();
    w.put(&REPLY_TAG).put(&id);
    w
}

/// A solved reply's bytes, from borrowed parts (the worker keeps them for the next job).
fn encode_solved(id: u32, design: &Design, quality: &Quality, edited: Option<&Edited>) -> Vec<u8> {
    let mut w = reply_head(id);
    w.put(&0u8).put(design).put(quality).put(&edited.is_some());
    if let Some(e) = edited {
        w.put(e);
    }
    w.finish()
}

fn encode_refusal(id: u32, message: &String) -> Vec<u8> {
    let mut w = reply_head(id);
    w.put(&1u8).put(message);
    w.finish()
}

/// Reads a reply: its job id and outcome.
pub fn decode_reply(bytes: &[u8]) -> Result<(u32, Outcome), PackError> {
    let mut r = Reader::new(bytes);
    if r.get::<u32>()? != REPLY_TAG {
        return Err(PackError::Invalid("not a solve reply"));
    }
    let id = r.get()?;
    let outcome = match r.get::<u8>()? {
        0 => Outcome::Solved(Box::new((r.get()?, r.get()?, r.get()?))),
        1 => Outcome::Refused(r.get()?),
        2 => Outcome::NeedsRegion,
        _ => return Err(PackError::Invalid("reply kind")),
    };
    Ok((id, outcome))
}

/// The solver side, living in the worker: one region's solver (kept between jobs, so its
/// matrices and symbolic factorizations are reused) and the key it was built for, with the last
/// design it sent.
#[derive(Debug, Default)]
pub struct SolveWorker {
    held: Option<(String, DesignSolver)>,
    /// The strokes of the last committed design, whose live-preview rows idle time prepares
    /// ([`SolveWorker::warm`]); `None` when there is nothing to prepare.
    warm: Option<Vec<StrokeInput>>,
    /// The last design sent: its strokes, whether a preview's, the design and its quality. A job
    /// for the same strokes (its features changed) reuses it.
    design: Option<(Vec<StrokeInput>, bool, Design, Quality)>,
}

impl SolveWorker {
    /// A worker holding no region yet.
    pub fn new() -> SolveWorker {
        SolveWorker::default()
    }

    /// One bounded step of preparing the live previews of the next stroke (the constraint rows
    /// of the last committed design's strokes), for the worker's idle time. Returns whether
    /// another step is wanted.
    pub fn warm(&mut self) -> bool {
        let (Some((_, solver)), Some(strokes)) = (&mut self.held, &self.warm) else {
            return false;
        };
        let more = matches!(solver.warm_preview(strokes), Ok(false));
        if !more {
            self.warm = None;
        }
        more
    }

    /// Runs one job's bytes; returns the reply's bytes. Bytes that are not a job are answered
    /// with id 0 and the reason.
    pub fn run(&mut self, job: &[u8]) -> Vec<u8> {
        let j = match Job::decode(job) {
            Ok(j) => j,
            Err(e) => return encode_refusal(0, &format!("solve request: {e}")),
        };
        let id = j.id;
        match self.answer(j) {
            Ok(edited) => match &self.design {
                Some((_, _, d, q)) => encode_solved(id, d, q, edited.as_ref()),
                None => encode_refusal(id, &"no design".to_string()),
            },
            Err(outcome) => encode_reply(id, &outcome),
        }
    }

    /// Makes what a job asks for: the design (kept in `self.design`) and, when it names
    /// features, the edited mesh (returned). An `Err` is the reply.
    fn answer(&mut self, job: Job) -> Result<Option<Edited>, Outcome> {
        if let Some((mesh, spec)) = job.region {
            self.design = None;
            match DesignSolver::new(mesh, &spec) {
                Ok(s) => self.held = Some((job.key.clone(), s)),
                Err(e) => {
                    self.held = None;
                    return Err(Outcome::Refused(e.to_string()));
                }
            }
        }
        let solver = match &mut self.held {
            Some((key, solver)) if *key == job.key => solver,
            _ => return Err(Outcome::NeedsRegion),
        };
        // The design at hand serves a job for the same strokes (a preview's only previews; the
        // key names the scale setting, so it is the job's).
        let at_hand = matches!(&self.design,
            Some((s, preview, _, _)) if *s == job.strokes && (!preview || job.preview));
        if !at_hand {
            self.warm = None;
            let opts = DesignOptions::default()
                .with_preview(job.preview)
                .with_scale(job.scale);
            let d = solver
                .solve(&job.strokes, opts)
                .map_err(|e| Outcome::Refused(e.to_string()))?;
            if !job.preview {
                self.warm = Some(job.strokes.clone());
            }
            let q = d.quality();
            self.design = Some((job.strokes, job.preview, d, q));
        }
        if job.features.is_empty() {
            return Ok(None);
        }
        let Some((_, _, d, _)) = &self.design else {
            return Err(Outcome::Refused("no design".into()));
        };
        let opts = EditOptions {
            refine: job.refine,
            ..EditOptions::default()
        };
        feature::apply(solver.mesh(), solver.region(), d, &job.features, opts)
            .map(Some)
            .map_err(|e| Outcome::Refused(e.to_string()))
    }
}
