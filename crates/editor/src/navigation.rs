//! Pointer tracking for navigation: one pointer orbits (or pans with the middle/right button or
//! a modifier), two pointers pinch-zoom and pan. Mouse, pen and touch arrive as the same events.

use crate::OrbitCamera;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Drag {
    Orbit,
    Pan,
}

#[derive(Debug, Clone, Copy)]
struct Active {
    id: i32,
    x: f32,
    y: f32,
    drag: Drag,
}

/// Pointers currently pressed on the canvas.
#[derive(Debug, Default)]
pub struct Pointers {
    active: Vec<Active>,
}

impl Pointers {
    /// A pointer was pressed. `button`: 0 left, 1 middle, 2 right; `modifiers`: bit 0 shift, bit 1 ctrl/meta.
    pub fn down(&mut self, id: i32, x: f32, y: f32, button: i32, modifiers: u32) {
        if !(x.is_finite() && y.is_finite()) {
            return;
        }
        let drag = if button == 1 || button == 2 || modifiers & 0b11 != 0 {
            Drag::Pan
        } else {
            Drag::Orbit
        };
        self.active.retain(|a| a.id != id);
        if self.active.len() < 2 {
            self.active.push(Active { id, x, y, drag });
        }
    }

    /// A pointer was released or cancelled.
    pub fn up(&mut self, id: i32) {
        self.active.retain(|a| a.id != id);
    }

    /// Applies a move to the camera; returns whether it changed.
    pub fn moved(&mut self, id: i32, x: f32, y: f32, height: f32, cam: &mut OrbitCamera) -> bool {
        if !(x.is_finite() && y.is_finite()) {
            return false;
        }
        let Some(i) = self.active.iter().position(|a| a.id == id) else {
            return false;
        };
        if self.active.len() == 2 {
            let other = self.active[1 - i];
            let me = self.active[i];
            let (cx0, cy0) = ((me.x + other.x) * 0.5, (me.y + other.y) * 0.5);
            let d0 = ((me.x - other.x).powi(2) + (me.y - other.y).powi(2)).sqrt();
            let (cx1, cy1) = ((x + other.x) * 0.5, (y + other.y) * 0.5);
            let d1 = ((x - other.x).powi(2) + (y - other.y).powi(2)).sqrt();
            if d0 > 1.0 && d1 > 1.0 {
                cam.zoom(d1 / d0);
            }
            cam.pan(cx1 - cx0, cy1 - cy0, height);
        } else {
            let a = self.active[i];
            let (dx, dy) = (x - a.x, y - a.y);
            match a.drag {
                Drag::Orbit => cam.orbit(dx, dy, height),
                Drag::Pan => cam.pan(dx, dy, height),
            }
        }
        self.active[i].x = x;
        self.active[i].y = y;
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pinch_zooms_and_single_drag_orbits() {
        let mut p = Pointers::default();
        let mut c = OrbitCamera::default();
        p.down(1, 100.0, 100.0, 0, 0);
        let yaw = c.yaw;
        assert!(p.moved(1, 120.0, 100.0, 500.0, &mut c));
        assert!(c.yaw != yaw);
        p.down(2, 200.0, 100.0, 0, 0);
        let d = c.distance;
        p.moved(2, 300.0, 100.0, 500.0, &mut c);
        assert!(c.distance < d);
        p.up(1);
        p.up(2);
        assert!(!p.moved(1, 0.0, 0.0, 500.0, &mut c));
    }
}
