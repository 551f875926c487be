//! Which baseline, its parameters (one struct per method, defaults in one place), and
//! where each applies.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::Baseline;
use crate::mpc::{MpcBaseline, MpcConfig};
use crate::satellite::{SatelliteBaseline, SatelliteConfig};
use crate::voronoi::{VoronoiBaseline, VoronoiConfig};

/// The three methods of the comparison.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum BaselineKind {
    /// Voronoi area-minimisation pursuit with one guard per attacker (Deng & Kong 2020).
    Voronoi,
    /// Satellite-style orbits around each attacker (Chen et al. 2024, T-ASE).
    Satellite,
    /// A regular polygon per attacker by model-predictive control (Chen et al. 2024, RA-L).
    Mpc,
}

impl BaselineKind {
    /// Every baseline, in the order of the comparison's tables.
    pub const ALL: [BaselineKind; 3] = [BaselineKind::Voronoi, BaselineKind::Satellite, BaselineKind::Mpc];

    /// The name on the command line and in outputs.
    pub fn name(self) -> &'static str {
        match self {
            BaselineKind::Voronoi => "voronoi",
            BaselineKind::Satellite => "satellite",
            BaselineKind::Mpc => "mpc",
        }
    }

    /// The fewest defenders per attacker the method needs: a guard and a pursuer (Voronoi),
    /// a ring or a polygon of three (satellite, MPC).
    pub fn defenders_per_attacker(self) -> usize {
        match self {
            BaselineKind::Voronoi => 2,
            BaselineKind::Satellite | BaselineKind::Mpc => 3,
        }
    }

    /// Whether the method applies to N defenders against M attackers; the error says why not.
    pub fn check_team(self, defenders: usize, attackers: usize) -> Result<(), BaselineError> {
        let per = self.defenders_per_attacker();
        if attackers == 0 || defenders < per * attackers {
            return Err(BaselineError::TeamTooSmall { baseline: self.name(), defenders, attackers, per });
        }
        Ok(())
    }
}

/// How a baseline guides once it has captured (see [`crate::handover`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum GuidingMode {
    /// Each group keeps around its attacker, its middle member on the far side from the
    /// safe area ([`crate::handover::EscortGuiding`]).
    #[default]
    Escort,
    /// The notes' hand-over: the captured configuration translated rigidly toward the
    /// safe area ([`crate::handover::RigidGuiding`]).
    Rigid,
}

/// The baselines' parameters, one struct per method (notes/baselines.md; the \[R\] choices
/// are fixed across experiments).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BaselineConfig {
    /// The Voronoi baseline's.
    pub voronoi: VoronoiConfig,
    /// The satellite baseline's.
    pub satellite: SatelliteConfig,
    /// The MPC baseline's.
    pub mpc: MpcConfig,
    /// How they guide after a capture (escort).
    pub guiding: GuidingMode,
}

impl BaselineConfig {
    /// A fresh controller of `kind` for one mission.
    pub fn build(&self, kind: BaselineKind) -> Box<dyn Baseline> {
        match kind {
            BaselineKind::Voronoi => Box::new(VoronoiBaseline::new(self.voronoi)),
            BaselineKind::Satellite => Box::new(SatelliteBaseline::new(self.satellite)),
            BaselineKind::Mpc => Box::new(MpcBaseline::new(self.mpc)),
        }
    }
}

/// Why a baseline cannot run a mission.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum BaselineError {
    /// Too few defenders for the method's groups.
    #[error(
        "the {baseline} baseline needs at least {per} defenders per attacker ({needed} for {attackers} attackers); \
         this scenario has {defenders}",
        needed = per * attackers
    )]
    TeamTooSmall {
        /// The method.
        baseline: &'static str,
        /// N.
        defenders: usize,
        /// M.
        attackers: usize,
        /// Defenders per attacker it needs.
        per: usize,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mpc_needs_three_defenders_per_attacker_and_says_so() {
        assert!(BaselineKind::Mpc.check_team(9, 3).is_ok());
        let err = BaselineKind::Mpc.check_team(8, 3).unwrap_err();
        assert!(err.to_string().contains("at least 3 defenders per attacker (9 for 3 attackers)"), "{err}");
        assert!(BaselineKind::Voronoi.check_team(6, 3).is_ok());
        assert!(BaselineKind::Satellite.check_team(3, 0).is_err());
    }
}
