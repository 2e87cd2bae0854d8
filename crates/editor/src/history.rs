//! Undo and redo over procedural snapshots: each step stores the [`Session`] from before it, which
//! is small (strokes and features, not meshes) and restores exactly by re-solving.

use serde_json::{json, Value};

use crate::session::Session;

/// Most steps kept.
pub const LIMIT: usize = 200;

/// Undo / redo stacks.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct History {
    past: Vec<Session>,
    future: Vec<Session>,
}

impl History {
    /// Records the state from before a change (the redo stack is dropped).
    pub fn record(&mut self, before: Session) {
        if self.past.last() == Some(&before) {
            return;
        }
        self.past.push(before);
        if self.past.len() > LIMIT {
            self.past.remove(0);
        }
        self.future.clear();
    }

    /// The state to go back to, given the current one (which becomes redoable).
    pub fn undo(&mut self, current: Session) -> Option<Session> {
        let s = self.past.pop()?;
        self.future.push(current);
        Some(s)
    }

    /// The state to go forward to, given the current one.
    pub fn redo(&mut self, current: Session) -> Option<Session> {
        let s = self.future.pop()?;
        self.past.push(current);
        Some(s)
    }

    /// Puts a step back after a failed undo or redo.
    pub fn revert(&mut self, undone: bool, step: Session) {
        if undone {
            self.future.pop();
            self.past.push(step);
        } else {
            self.past.pop();
            self.future.push(step);
        }
    }

    /// Whether there is something to undo.
    pub fn can_undo(&self) -> bool {
        !self.past.is_empty()
    }

    /// Whether there is something to redo.
    pub fn can_redo(&self) -> bool {
        !self.future.is_empty()
    }

    /// Forgets everything (a new model).
    pub fn clear(&mut self) {
        self.past.clear();
        self.future.clear();
    }

    /// The history with the older half of the undo steps and the farther half of the redo steps
    /// dropped (to fit a full storage), or `None` when it has no step to drop.
    pub fn halved(&self) -> Option<History> {
        if self.past.is_empty() && self.future.is_empty() {
            return None;
        }
        let back_half = |v: &[Session]| v[v.len().div_ceil(2)..].to_vec();
        Some(History {
            past: back_half(&self.past),
            future: back_half(&self.future),
        })
    }

    /// As JSON, for the autosave.
    pub fn to_value(&self) -> Value {
        let list = |v: &[Session]| v.iter().map(Session::to_value).collect::<Vec<_>>();
        json!({"past": list(&self.past), "future": list(&self.future)})
    }

    /// From [`History::to_value`]'s JSON; a malformed entry makes the whole history empty.
    pub fn from_value(v: &Value) -> Result<Self, String> {
        let list = |k: &str| -> Result<Vec<Session>, String> {
            match v.get(k) {
                None => Ok(Vec::new()),
                Some(a) => a
                    .as_array()
                    .ok_or(format!("history.{k} must be an array"))?
                    .iter()
                    .take(LIMIT)
                    .map(Session::from_value)
                    .collect(),
            }
        };
        Ok(Self {
            past: list("past")?,
            future: list("future")?,
        })
    }
}

#[cfg(test)]
mod halving_tests {
    use super::*;

    #[test]
    fn halving_keeps_the_newest_steps_and_ends() {
        let mut h = History::default();
        assert_eq!(h.halved(), None);
        // Sessions told apart by their view.
        let s = |n: usize| Session {
            view: Some(crate::session::View {
                yaw: n as f64,
                pitch: 0.0,
                distance: 1.0,
                target: [0.0; 3],
            }),
            ..Session::default()
        };
        for n in 0..5 {
            h.record(s(n));
        }
        let half = h.halved().expect("steps to drop");
        assert_eq!(half.past, vec![s(3), s(4)]);
        let quarter = half.halved().expect("one more");
        assert_eq!(quarter.past, vec![s(4)]);
        let none = quarter.halved().expect("the last");
        assert!(none.past.is_empty() && none.future.is_empty());
        assert_eq!(none.halved(), None);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use streamform_solver::stroke::{Family, StrokeInput};

    fn with(n: usize) -> Session {
        Session {
            strokes: (0..n)
                .map(|i| StrokeInput {
                    family: Family::U,
                    points: vec![[i as f64, 0.0, 0.0], [i as f64, 1.0, 0.0]],
                })
                .collect(),
            ..Session::default()
        }
    }

    #[test]
    fn undo_redo_walk_the_steps_and_survive_json() {
        let mut h = History::default();
        assert!(!h.can_undo() && !h.can_redo());
        h.record(with(0));
        h.record(with(1)); // now at 2 strokes
        assert_eq!(h.undo(with(2)), Some(with(1)));
        assert_eq!(h.undo(with(1)), Some(with(0)));
        assert_eq!(h.undo(with(0)), None);
        assert_eq!(h.redo(with(0)), Some(with(1)));
        let saved = History::from_value(&h.to_value()).expect("round trip");
        assert_eq!(saved, h);
        h.record(with(1)); // a new step drops the redo stack
        assert!(!h.can_redo());
        assert!(History::from_value(&json!({"past": [5]})).is_err());
    }
}
