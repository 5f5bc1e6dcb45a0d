//! Every link's pose relative to its parent link, as `/tf` carries them (what ROS's
//! robot_state_publisher publishes from joint states): a fixed joint's once, a moving one's
//! at every update.

use super::dynamics::Workspace;
use super::{Motion, Robot};
use crate::error::Result;
use nalgebra::Isometry3;

/// One link of the tree below the root: the frames of a transform `parent_from_child`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LinkFrame<'a> {
    /// The parent link's name (the transform's `frame_id`).
    pub parent: &'a str,
    /// This link's name (`child_frame_id`).
    pub child: &'a str,
    /// Its joint moves (revolute or prismatic, a mimic included); else fixed.
    pub moving: bool,
}

impl Robot {
    /// The root link's name (the URDF tree's root).
    pub fn root_link(&self) -> &str {
        &self.bodies[0].link_name
    }

    /// Every link but the root with its parent, in the order of
    /// [`parent_from_child_into`](Self::parent_from_child_into).
    pub fn link_frames(&self) -> impl Iterator<Item = LinkFrame<'_>> + '_ {
        self.bodies.iter().filter_map(|b| {
            b.parent.map(|p| LinkFrame {
                parent: &self.bodies[p].link_name,
                child: &b.link_name,
                moving: b.motion != Motion::Fixed,
            })
        })
    }

    /// `parent_from_child` of every link of [`link_frames`](Self::link_frames) at the
    /// coordinates `q` (mimic joints follow their sources); `out` holds one per link.
    /// Allocation-free.
    pub fn parent_from_child_into(
        &self,
        q: &[f64],
        ws: &mut Workspace,
        out: &mut [Isometry3<f64>],
    ) -> Result<()> {
        self.check_coordinates("q", q)?;
        self.expand(q, &mut ws.q_body, true);
        let moved = self
            .bodies
            .iter()
            .zip(&ws.q_body)
            .filter(|(b, _)| b.parent.is_some());
        for ((b, &qi), o) in moved.zip(out.iter_mut()) {
            *o = b.parent_from_joint * b.motion.at(&b.axis, qi);
        }
        Ok(())
    }
}
