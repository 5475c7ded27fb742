//! The simulation's units: positions in whole millimetres, as the flights compute them,
//! and in metres, as fitness, reports and pictures use them.

use glam::{DVec3, IVec3};

use crate::layout::{DroneResult, MILLI};

/// A drone's position in millimetres (the simulation's integer units).
pub fn position_mm(r: &DroneResult) -> IVec3 {
    IVec3::new(r.x, r.y, r.z)
}

/// A position in millimetres, in metres (for fitness, reports and pictures).
pub fn metres(p: IVec3) -> DVec3 {
    p.as_dvec3() / f64::from(MILLI)
}
