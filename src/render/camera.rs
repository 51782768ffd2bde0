//! The camera's view and projection, in Vulkan's clip space.
//!
//! Vulkan's clip space has depth in 0..1 and +Y pointing *down* the framebuffer. glam's
//! `*_rh` projections already produce 0..1 depth; the Y flip is done by a negative viewport
//! height (see `vk::pipeline`), so the matrices here are the textbook right-handed ones.

use glam::{Mat4, Vec3};

/// How the camera projects the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// `fov_y_deg`: the vertical field of view in degrees.
    Perspective { fov_y_deg: f32 },
    /// `height`: world units spanned vertically; the width follows the aspect ratio.
    Orthographic { height: f32 },
}

/// A camera placed in the world (Z-up by default, docs/conventions.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub position: Vec3,
    pub target: Vec3,
    pub up: Vec3,
    pub projection: Projection,
    pub near: f32,
    pub far: f32,
}

impl Camera {
    /// World → view: a right-handed look-at (the camera looks down its −Z).
    pub fn view(&self) -> Mat4 {
        Mat4::look_at_rh(self.position, self.target, self.up)
    }

    /// View → clip for an image of the given width / height.
    pub fn projection(&self, aspect: f32) -> Mat4 {
        match self.projection {
            Projection::Perspective { fov_y_deg } => {
                Mat4::perspective_rh(fov_y_deg.to_radians(), aspect, self.near, self.far)
            }
            Projection::Orthographic { height } => {
                let half_h = height * 0.5;
                let half_w = half_h * aspect;
                Mat4::orthographic_rh(-half_w, half_w, -half_h, half_h, self.near, self.far)
            }
        }
    }

    /// World → clip.
    pub fn view_projection(&self, aspect: f32) -> Mat4 {
        self.projection(aspect) * self.view()
    }
}
