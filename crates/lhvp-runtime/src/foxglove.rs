//! What a runtime builds for the recording's Foxglove channels: the exact
//! meshes that colour the seen surface, and the live server.

use std::net::SocketAddr;

use lhvp_record::foxglove::{FoxgloveJob, Live};
use lhvp_world::exact::ExactScene;

use crate::patrol::{Patrol, RunError};

/// The Foxglove channels' parts, alive for the whole run.
pub struct FoxgloveParts {
    exact: Option<ExactScene>,
    live: Option<Live>,
}

impl FoxgloveParts {
    /// Build them when `record` (and the server when `live`). A live
    /// server without the channels is refused.
    pub fn new(patrol: &Patrol, record: bool, live: Option<SocketAddr>) -> Result<Self, RunError> {
        if live.is_some() && !record {
            return Err(RunError::Invalid(
                "the live Foxglove server serves the recording's Foxglove channels: \
                 it needs them on"
                    .into(),
            ));
        }
        let live = match live {
            Some(a) => Some(
                Live::start(&a.ip().to_string(), a.port())
                    .map_err(|e| RunError::Invalid(e.to_string()))?,
            ),
            None => None,
        };
        Ok(FoxgloveParts {
            exact: record.then(|| ExactScene::new(&patrol.scene.scene)),
            live,
        })
    }

    /// The port of the live server, if one runs.
    pub fn live_port(&self) -> Option<u16> {
        self.live.as_ref().map(Live::port)
    }

    /// The recorder's job, if the channels are on.
    pub fn job<'a>(&'a self, patrol: &'a Patrol) -> Option<FoxgloveJob<'a>> {
        let exact = self.exact.as_ref()?;
        Some(FoxgloveJob {
            camera: patrol.robot.camera,
            scene: &patrol.scene.scene,
            seen: Some((
                exact,
                &patrol.bundle.dirs,
                patrol.bundle.depth_min_m,
                patrol.bundle.depth_max_m,
            )),
            live: self.live.as_ref(),
        })
    }
}
