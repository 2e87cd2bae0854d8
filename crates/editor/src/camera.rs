//! Orbit camera: rotate around a target, pan in the view plane, zoom along the view direction.

use glam::{Mat4, Vec3};

/// A camera orbiting `target` at `distance`, with yaw around +Y and pitch above the horizon.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitCamera {
    /// Point looked at.
    pub target: Vec3,
    /// Distance from the eye to the target.
    pub distance: f32,
    /// Rotation around the world +Y axis, radians.
    pub yaw: f32,
    /// Elevation, radians, kept inside (-pi/2, pi/2).
    pub pitch: f32,
    /// Vertical field of view, radians.
    pub fov_y: f32,
    /// Radius of the model being viewed (sets the clip planes).
    pub scene_radius: f32,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        Self {
            target: Vec3::ZERO,
            distance: 3.0,
            yaw: 0.6,
            pitch: 0.35,
            fov_y: 0.7,
            scene_radius: 1.0,
        }
    }
}

const PITCH_LIMIT: f32 = 1.55;

impl OrbitCamera {
    /// Unit vector from the target towards the eye.
    pub fn back(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        Vec3::new(cp * sy, sp, cp * cy)
    }

    /// Eye position.
    pub fn eye(&self) -> Vec3 {
        self.target + self.back() * self.distance
    }

    /// World-from-view rotation axes: (right, up) in world space.
    pub fn right_up(&self) -> (Vec3, Vec3) {
        let back = self.back();
        let right = Vec3::Y.cross(back).normalize_or(Vec3::X);
        (right, back.cross(right))
    }

    /// View matrix (world to camera).
    pub fn view_from_world(&self) -> Mat4 {
        let (_, up) = self.right_up();
        Mat4::look_at_rh(self.eye(), self.target, up)
    }

    /// Projection with clip planes that enclose the scene; depth range 0..1 (wgpu convention).
    pub fn clip_from_view(&self, aspect: f32) -> Mat4 {
        let far = self.distance + 2.0 * self.scene_radius;
        let near = (self.distance - 2.0 * self.scene_radius).max(far * 1e-4);
        Mat4::perspective_rh(self.fov_y, aspect.max(1e-3), near, far)
    }

    /// Combined view-projection matrix.
    pub fn clip_from_world(&self, aspect: f32) -> Mat4 {
        self.clip_from_view(aspect) * self.view_from_world()
    }

    /// Frames a bounding box so the whole model is visible, keeping the viewing direction.
    pub fn fit(&mut self, min: Vec3, max: Vec3) {
        let center = (min + max) * 0.5;
        let radius = ((max - min).length() * 0.5).max(1e-6);
        self.target = center;
        self.scene_radius = radius;
        self.distance = radius / (self.fov_y * 0.5).sin() * 1.05;
    }

    /// Rotates by a pointer drag of `(dx, dy)` pixels on a viewport `height` pixels tall.
    pub fn orbit(&mut self, dx: f32, dy: f32, height: f32) {
        let k = std::f32::consts::PI / height.max(1.0);
        self.yaw -= dx * k;
        self.pitch = (self.pitch + dy * k).clamp(-PITCH_LIMIT, PITCH_LIMIT);
    }

    /// Moves the target in the view plane so that the point under the pointer follows it.
    pub fn pan(&mut self, dx: f32, dy: f32, height: f32) {
        let (right, up) = self.right_up();
        let units_per_px = 2.0 * self.distance * (self.fov_y * 0.5).tan() / height.max(1.0);
        self.target += (-dx * right + dy * up) * units_per_px;
    }

    /// World-space ray through pixel `(x, y)` of a `width x height` viewport: (origin, unit direction).
    pub fn ray(&self, x: f32, y: f32, width: f32, height: f32) -> (Vec3, Vec3) {
        let ndc_x = 2.0 * x / width.max(1.0) - 1.0;
        let ndc_y = 1.0 - 2.0 * y / height.max(1.0);
        let inv = self.clip_from_world(width / height.max(1.0)).inverse();
        let near = inv.project_point3(Vec3::new(ndc_x, ndc_y, 0.0));
        let far = inv.project_point3(Vec3::new(ndc_x, ndc_y, 1.0));
        (near, (far - near).normalize_or(-self.back()))
    }

    /// Zooms by `factor` (> 1 moves closer), limited to a sensible range around the model.
    pub fn zoom(&mut self, factor: f32) {
        if factor.is_finite() && factor > 0.0 {
            let r = self.scene_radius.max(1e-6);
            self.distance = (self.distance / factor).clamp(r * 0.02, r * 50.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_puts_the_box_in_view() {
        let mut c = OrbitCamera::default();
        c.fit(Vec3::new(-1.0, 0.0, -2.0), Vec3::new(3.0, 2.0, 0.0));
        let m = c.clip_from_world(1.0);
        for corner in [
            Vec3::new(-1.0, 0.0, -2.0),
            Vec3::new(3.0, 2.0, 0.0),
            Vec3::new(3.0, 0.0, -2.0),
        ] {
            let p = m.project_point3(corner);
            assert!(
                p.x.abs() <= 1.0 && p.y.abs() <= 1.0 && (0.0..=1.0).contains(&p.z),
                "{p:?}"
            );
        }
    }

    #[test]
    fn orbit_keeps_distance_and_clamps_pitch() {
        let mut c = OrbitCamera::default();
        let d = (c.eye() - c.target).length();
        c.orbit(100.0, 1e6, 500.0);
        assert!((c.eye() - c.target).length() - d < 1e-4);
        assert!(c.pitch <= PITCH_LIMIT);
        c.zoom(0.0);
        c.zoom(f32::NAN);
        assert!(c.distance.is_finite() && (c.distance - d).abs() < 1e-4);
    }

    #[test]
    fn centre_ray_hits_the_target() {
        let c = OrbitCamera::default();
        let (o, d) = c.ray(50.0, 50.0, 100.0, 100.0);
        let t = (c.target - o).dot(d);
        assert!((o + d * t - c.target).length() < 1e-3);
    }

    #[test]
    fn pan_moves_target_in_view_plane() {
        let mut c = OrbitCamera::default();
        let before = c.target;
        c.pan(10.0, 0.0, 100.0);
        let moved = c.target - before;
        assert!(moved.dot(c.back()).abs() < 1e-5 && moved.length() > 0.0);
    }
}
