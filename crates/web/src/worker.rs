//! Solves in a Web Worker: the page's [`crate::Handle`] sends the strokes of an edit whose design
//! would take longer than a frame, a [`SolveWorker`] in the worker solves them on the same region
//! and sends the design back; the page keeps drawing the last result meanwhile.
//!
//! Messages are [`streamform_solver::pack`] bytes. A job: id, the region's key, the mesh and
//! region spec when the worker may not have them yet, the strokes. A reply: id, then the design
//! and its quality, or the reason the strokes were refused, or a request for the region.

use streamform_solver::design::{Design, DesignOptions, DesignSolver, Quality};
use streamform_solver::pack::{PackError, Reader, Writer};
use streamform_solver::region::RegionSpec;
use streamform_solver::stroke::StrokeInput;
use streamform_solver::TriMesh;
use wasm_bindgen::prelude::*;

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
    /// A live preview of a stroke being drawn (solved with carried orderings, see
    /// [`DesignOptions::preview`]).
    pub preview: bool,
}

/// What came of a job.
#[derive(Debug)]
pub enum Outcome {
    /// The design and its quality.
    Solved(Box<(Design, Quality)>),
    /// The strokes were refused (the message says why).
    Refused(String),
    /// The worker does not hold the job's region: send it again with the region.
    NeedsRegion,
}

const JOB_TAG: u32 = 0x5346_4a32; // "SFJ2"
const REPLY_TAG: u32 = 0x5346_5231; // "SFR1"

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
        w.put(&self.strokes).put(&self.preview);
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
        })
    }
}

/// A reply's bytes.
pub fn encode_reply(id: u32, outcome: &Outcome) -> Vec<u8> {
    let mut w = Writer::new();
    w.put(&REPLY_TAG).put(&id);
    match outcome {
        Outcome::Solved(b) => w.put(&0u8).put(&b.0).put(&b.1),
        Outcome::Refused(m) => w.put(&1u8).put(m),
        Outcome::NeedsRegion => w.put(&2u8),
    };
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
        0 => Outcome::Solved(Box::new((r.get()?, r.get()?))),
        1 => Outcome::Refused(r.get()?),
        2 => Outcome::NeedsRegion,
        _ => return Err(PackError::Invalid("reply kind")),
    };
    Ok((id, outcome))
}

/// The solver side, living in the worker: one region's solver (kept between jobs, so its
/// matrices and symbolic factorizations are reused) and the key it was built for.
#[wasm_bindgen]
#[derive(Debug, Default)]
pub struct SolveWorker {
    held: Option<(String, DesignSolver)>,
    /// The strokes of the last committed design, whose live-preview rows idle time prepares
    /// ([`SolveWorker::warm`]); `None` when there is nothing to prepare.
    warm: Option<Vec<StrokeInput>>,
}

#[wasm_bindgen]
impl SolveWorker {
    /// A worker holding no region yet.
    #[wasm_bindgen(constructor)]
    pub fn new() -> SolveWorker {
        crate::install_panic_hook();
        streamform_solver::design::set_clock(crate::now_ms);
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
        match Job::decode(job) {
            Ok(j) => encode_reply(j.id, &self.solve(j)),
            Err(e) => encode_reply(0, &Outcome::Refused(format!("solve request: {e}"))),
        }
    }
}

impl SolveWorker {
    /// Solves a job (also used natively by the tests).
    pub fn solve(&mut self, job: Job) -> Outcome {
        if let Some((mesh, spec)) = job.region {
            match DesignSolver::new(mesh, &spec) {
                Ok(s) => self.held = Some((job.key.clone(), s)),
                Err(e) => {
                    self.held = None;
                    return Outcome::Refused(e.to_string());
                }
            }
        }
        match &mut self.held {
            Some((key, solver)) if *key == job.key => {
                let opts = DesignOptions::default().with_preview(job.preview);
                self.warm = None;
                match solver.solve(&job.strokes, opts) {
                    Ok(d) => {
                        if !job.preview {
                            self.warm = Some(job.strokes.clone());
                        }
                        let q = d.quality();
                        Outcome::Solved(Box::new((d, q)))
                    }
                    Err(e) => Outcome::Refused(e.to_string()),
                }
            }
            _ => Outcome::NeedsRegion,
        }
    }
}
