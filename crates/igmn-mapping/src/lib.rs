//! # igmn-mapping — feature-based maps of Gaussian components
//!
//! The paper's feature-based mapping: a local IGMN learns the recent readings (laser or sonar
//! points in map coordinates, from the dead-reckoning pose); every N scans it is aligned to the
//! global IGMN, the pose is corrected by that alignment, and the two are merged. [`Mapper`] does
//! this for any beam layout; [`Grid`] turns the map into an occupancy image (PNG, or a ROS
//! `map_server` PGM + YAML pair); [`CarmenLog`] reads CARMEN logs.
//!
//! ```
//! use igmn_mapping::{Mapper, MapperConfig, ScanGeometry};
//!
//! // A robot driving along a wall at y = 1 m, scanning it with 31 beams.
//! let geom = ScanGeometry::fan(31, std::f64::consts::PI, 8.0);
//! let mut m = Mapper::new(MapperConfig::new([(-1.0, 11.0), (-1.0, 3.0)]))?;
//! for step in 0..20 {
//!     let x = 0.2 * step as f64;
//!     let ranges: Vec<f64> = geom
//!         .bearings
//!         .iter()
//!         .map(|b| if b.sin() > 0.05 { (1.0 / b.sin()).min(8.0) } else { 8.0 })
//!         .collect();
//!     m.add_scan((x, 0.0, 0.0), &geom, &ranges)?;
//! }
//! m.flush()?;
//! assert!(!m.global().is_empty());
//! for c in m.global().components() {
//!     assert!((c.mean()[1] - 1.0).abs() < 0.05); // every component lies on the wall
//! }
//! # Ok::<(), igmn_mapping::MapError>(())
//! ```

pub mod align;
mod carmen;
mod cellhash;
pub mod eval;
#[cfg(feature = "experiments")]
pub mod experiments;
mod grid;
mod logrun;
mod mapper;
mod rigid;
pub mod slam;

pub use align::{AlignConfig, Alignment, Blob};
pub use carmen::{CarmenError, CarmenLog, Entry, Odom, Scan};
pub use eval::{Errors, ate, ate_fitted, rpe, rpe_relations, wobbled_odometry};
pub use grid::{Grid, GridError, png_grey};
pub use logrun::{
    LogMap, SlamRun, dead_reckoned_bounds, log_geometry, log_scans, map_log, max_range_of,
    slam_log, tum,
};
pub use mapper::{MapError, MapStep, Mapper, MapperConfig, Matching, ScanGeometry};
pub use rigid::{Rigid, wrap};
