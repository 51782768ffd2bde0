//! A scene made ready for the window: the renderer's description, the camera flight and the
//! overlay lines. Built once the device is known (at the window's creation) and again for every
//! reload or dropped file — on the reload thread, so it needs nothing but the scene and what
//! the device supports.

use super::flight_choice as flight;
use crate::cli::overlay_lines;
use anyhow::Context;
use tessera::render::overlay::OverlayLines;
use tessera::render::SceneDesc;
use tessera::scene::camera_flight::CameraFlight;
use tessera::scene::normal_source::EncodeCache;
use tessera::scene::{prepare_for_viewer_reusing, DeviceSupport, Scene};

/// What the viewer draws of one scene.
pub struct ViewerScene {
    /// Every normal map in all three formats, so the M key can cycle them without an upload.
    pub desc: SceneDesc,
    /// The camera flight (`[camera.path]` or `--fly`); without one the scene camera stands still.
    pub flight: Option<CameraFlight>,
    /// Lines uploaded with the presenter; `ViewApp::overlays` picks the layers shown.
    pub overlay: OverlayLines,
}

impl ViewerScene {
    /// Prepares `scene` (`label` names it in errors) for a device with `support`; `fly` is
    /// `--fly`'s period. `encoded` is kept from one scene to the next, so that a reload does
    /// not encode again the normal maps that did not change.
    pub fn new(
        scene: &Scene,
        label: &str,
        support: DeviceSupport,
        fly: Option<f64>,
        encoded: &mut EncodeCache,
    ) -> anyhow::Result<Self> {
        let desc = prepare_for_viewer_reusing(scene, support, encoded)
            .with_context(|| label.to_string())?;
        let flight = flight::choose(scene.camera_path.as_ref(), desc.camera, fly)?;
        let overlay = overlay_lines::build(scene, flight.as_ref());
        Ok(Self {
            desc,
            flight,
            overlay,
        })
    }
}
