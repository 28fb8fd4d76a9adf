//! The paper's figures as a registry: one table of the showcase cases (μ̄,
//! Ki, initial state, and what the paper reports there) and one table of
//! figure specs (id, caption, how it is drawn, and so what data it needs).
//!
//! The tables drive everything that names a figure: [`plan`] turns the wanted
//! ids into the studies `reproduce` runs ([`crate::study::reproduce::Plan`]),
//! [`figure_id`] resolves the names `--only` accepts, and [`figures`] builds
//! the report's figures in the table's order from the computed
//! [`Reproduction`]. The study layer only computes data; this layer turns it
//! into figures, numbers and claims.
//!
//! To add a figure: a [`FigureSpec`] row in [`FIGURES`] (with a new [`Draw`]
//! variant, its [`Draw::add_needs`] arm and its builder in `draw.rs`, if no
//! existing kind of drawing fits).

use crate::analysis::RegimeKind;
use crate::output::plot::Figure;
use crate::study::reproduce::{Case, Plan, Reproduction, Start};
use std::collections::BTreeSet;

mod bands;
mod claims;
mod delay;
mod draw;
mod showcase;

pub use bands::{
    both, Band, Fraction, PaperBand, ABOUT_HALF_WIDTH, BAND_RULES, FIG06_SAME_TYPE, FIG15_LAMBDA1,
    FIG16_DL_02, FIG16_DL_04, FIG17_NU, FIG19_FALLS, PAPER_BANDS,
};
pub use claims::{claims, error_fractions, numbers, ErrorFractions};

/// A figure with the paper's caption and our notes.
#[derive(Debug, Clone)]
pub struct FigureEntry {
    /// The figure.
    pub figure: Figure,
    /// The paper's caption.
    pub caption: String,
    /// Our notes: how it was computed and how it compares.
    pub notes: String,
}

const fn case(mu_bar: f64, k_i: f64, start: Start) -> Case {
    Case { mu_bar, k_i, start }
}

/// μ̄ = 0.7, Ki = 3: both periodic (Fig. 7).
pub const MU_0_7: Case = case(0.7, 3.0, Start::Initial);
/// μ̄ = 1.114, Ki = 3, from rest at the horizontal (θ0 = −π/2): both periodic,
/// rotating opposite ways (Figs. 7, 8, 19, 20, A.22). The paper does not give
/// its initial state; this one reproduces its opposite rotation (see the basin map).
pub const MU_1_114: Case = case(1.114, 3.0, Start::Opposite);
/// μ̄ = 1.2, Ki = 3: both chaotic (Figs. 9–11, A.23–A.25).
pub const MU_1_2: Case = case(1.2, 3.0, Start::Initial);
/// μ̄ = 2.2, Ki = 3: both chaotic (Figs. 12–14, A.26–A.28).
pub const MU_2_2: Case = case(2.2, 3.0, Start::Initial);
/// μ̄ = 2.6, Ki = 3: both periodic (Fig. 7).
pub const MU_2_6: Case = case(2.6, 3.0, Start::Initial);
/// μ̄ = 3.0, Ki = 3: reference periodic, hybrid chaotic (Figs. 19–20).
pub const MU_3_0: Case = case(3.0, 3.0, Start::Initial);
/// μ̄ = 1.2, Ki = 10: both chaotic, a closer match (Figs. 21, A.29).
pub const MU_1_2_KI10: Case = case(1.2, 10.0, Start::Initial);

/// A showcase case and what the paper reports there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperCase {
    /// μ̄, Ki, initial state.
    pub case: Case,
    /// The paper's classification of (reference, hybrid).
    pub regimes: (RegimeKind, RegimeKind),
    /// The paper's `(err_λ1, err_dL, err_ν)` (Eqs. 31–33), where it gives them.
    pub errors: Option<[f64; 3]>,
}

/// The paper's showcase cases, each compared in full (numbers, claims), in
/// the order of `results.json`.
pub const CASES: [PaperCase; 7] = {
    use RegimeKind::{Chaotic, Periodic};
    [
        PaperCase {
            case: MU_0_7,
            regimes: (Periodic, Periodic),
            errors: None,
        },
        PaperCase {
            case: MU_1_114,
            regimes: (Periodic, Periodic),
            errors: None,
        },
        PaperCase {
            case: MU_1_2,
            regimes: (Chaotic, Chaotic),
            errors: Some([0.1203, 0.1552, 0.0526]),
        },
        PaperCase {
            case: MU_2_2,
            regimes: (Chaotic, Chaotic),
            errors: Some([0.3680, 2.810e-4, 0.2792]),
        },
        PaperCase {
            case: MU_2_6,
            regimes: (Periodic, Periodic),
            errors: None,
        },
        PaperCase {
            case: MU_3_0,
            regimes: (Periodic, Chaotic),
            errors: None,
        },
        PaperCase {
            case: MU_1_2_KI10,
            regimes: (Chaotic, Chaotic),
            errors: Some([0.5722, 0.0919, 0.0332]),
        },
    ]
};

/// The μ̄ values of the Ki study (Figs. 19–20), each over the Ki grid.
pub const KI_STUDY: [Case; 3] = [MU_1_114, MU_1_2, MU_3_0];
/// Fig. 20's μ̄ = 1.114 series from three initial states, all at rest: θ0 = 0
/// (the default), θ0 = 0.1 and θ0 = −π/2 ([`MU_1_114`]'s start). How many E2
/// levels appear depends on the start (coexisting attractors); the paper does
/// not give its initial state.
pub const FIG20_STARTS: [Case; 3] = [
    case(1.114, 3.0, Start::Initial),
    case(1.114, 3.0, Start::Displaced),
    MU_1_114,
];
/// Where the Ki study also classifies the hybrid (the paper's transition near Ki ≈ 4).
pub const KI_CLASSIFIED: Case = MU_3_0;
/// The cases of Fig. 7's L2 errors, in the legend's order.
pub const L2_CASES: [Case; 3] = [MU_0_7, MU_1_114, MU_2_6];

/// Which λ1 sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sweep {
    /// Ki = 3 (Figs. 6, 15–17).
    Ki3,
    /// Ki = 10 (Fig. 18).
    Ki10,
}

/// Which piece of the hybrid rod a figure shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Piece {
    /// θc, the computational piece (the paper's main figures).
    Computational,
    /// θp, the physical piece (Appendix A).
    Physical,
}

/// A relative error of Eqs. 31–33.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Measure {
    /// `err_λ1` (Eq. 31).
    Lambda1,
    /// `err_dL` (Eq. 32).
    Dimension,
    /// `err_ν` (Eq. 33).
    CorrelationExponent,
}

/// How a figure is drawn, and so what data it needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Draw {
    /// λ1 of both systems against μ̄.
    Lambda {
        /// The sweep.
        sweep: Sweep,
        /// Figure title.
        title: &'static str,
    },
    /// E2(τ) of the [`L2_CASES`].
    L2Cases,
    /// The state-space trajectory over the last fifth of the run.
    StateSpace {
        /// The case.
        case: Case,
        /// Hybrid piece shown.
        piece: Piece,
    },
    /// Angular velocity time series.
    Velocity {
        /// The case.
        case: Case,
        /// Hybrid piece shown.
        piece: Piece,
        /// The first tenth of the run only.
        zoom: bool,
    },
    /// Poincaré sections of both systems.
    Section {
        /// The case.
        case: Case,
        /// Hybrid piece shown.
        piece: Piece,
    },
    /// A relative error against μ̄ where both systems are chaotic (Ki = 3 sweep).
    Error {
        /// The measure.
        measure: Measure,
        /// The paper's threshold for this measure.
        threshold: f64,
    },
    /// E2 or E2h at `l2_time` against Ki for the [`KI_STUDY`] cases, and for
    /// `starts`, series from other initial states.
    KiStudy {
        /// E2h (Eq. 34) instead of E2 (Eq. 27).
        hybrid_only: bool,
        /// Further series: the Ki study from these cases' initial states.
        starts: &'static [Case],
    },
    /// The basin map (not in the paper).
    Basin,
    /// The PID extension (not in the paper).
    Pid,
    /// The showcase verdict map over μ̄ × Ki (not in the paper).
    StudyVerdict,
    /// The showcase rotation basin map (not in the paper).
    StudyBasin,
    /// λ1 and err_λ1 against the actuator delay (not in the paper).
    Delay,
}

impl Draw {
    /// Add the data this drawing needs to `plan`.
    pub fn add_needs(&self, plan: &mut Plan) {
        match *self {
            Draw::Lambda {
                sweep: Sweep::Ki3, ..
            }
            | Draw::Error { .. } => {
                plan.sweep_ki3 = true;
                if let Draw::Error {
                    measure: Measure::CorrelationExponent,
                    ..
                } = self
                {
                    plan.sweep_ki3_nu = true;
                }
            }
            Draw::Lambda {
                sweep: Sweep::Ki10, ..
            } => plan.sweep_ki10 = true,
            Draw::L2Cases => {
                for c in L2_CASES {
                    Plan::add(&mut plan.trajectories, c);
                }
            }
            Draw::StateSpace { case, .. } | Draw::Velocity { case, .. } => {
                Plan::add(&mut plan.trajectories, case);
            }
            Draw::Section { case, .. } => Plan::add(&mut plan.sections, case),
            Draw::KiStudy { starts, .. } => {
                for c in KI_STUDY {
                    Plan::add(&mut plan.ki_study, c);
                }
                for &c in starts {
                    Plan::add(&mut plan.ki_initial_states, c);
                }
                plan.ki_classify_at = Some(KI_CLASSIFIED.mu_bar);
            }
            Draw::Basin => plan.basin = true,
            Draw::Pid => plan.pid = true,
            Draw::StudyVerdict => plan.showcase_verdict = true,
            Draw::StudyBasin => plan.showcase_basin = true,
            Draw::Delay => plan.delay = true,
        }
    }
}

/// One figure: its id (file stem and report anchor), caption and drawing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FigureSpec {
    /// File stem and report anchor (`fig06`, `figA22`, `basin`).
    pub id: &'static str,
    /// The paper's caption, or ours for a figure the paper lacks.
    pub caption: &'static str,
    /// How it is drawn.
    pub draw: Draw,
}

const fn spec(id: &'static str, caption: &'static str, draw: Draw) -> FigureSpec {
    FigureSpec { id, caption, draw }
}

const fn velocity(case: Case, piece: Piece, zoom: bool) -> Draw {
    Draw::Velocity { case, piece, zoom }
}

const C: Piece = Piece::Computational;
const P: Piece = Piece::Physical;

/// Every figure, in the report's order.
pub const FIGURES: [FigureSpec; 29] = [
    spec("fig06", "Fig. 6. The Lyapunov exponents for the reference, λ1, and hybrid systems, λ̂1, when Ω = 1.", Draw::Lambda { sweep: Sweep::Ki3, title: "Largest Lyapunov exponent, Ω = 1, Kᵢ = 3" }),
    spec("fig07", "Fig. 7. The L2 error for Ω = 1 for three values of μ̄ with only periodic responses.", Draw::L2Cases),
    spec("fig08", "Fig. 8. The state space trajectories for the reference and hybrid systems with μ̄ = 1.114.", Draw::StateSpace { case: MU_1_114, piece: C }),
    spec("figA22", "Fig. A.22. The state space trajectories for the reference and hybrid systems with μ̄ = 1.114. Compare to Fig. 8.", Draw::StateSpace { case: MU_1_114, piece: P }),
    spec("fig09", "Fig. 9. The angular velocity time series of the reference and hybrid systems for μ̄ = 1.2.", velocity(MU_1_2, C, false)),
    spec("fig10", "Fig. 10. A zoomed in plot of the angular velocity time series of the reference and hybrid systems for μ̄ = 1.2.", velocity(MU_1_2, C, true)),
    spec("fig12", "Fig. 12. The angular velocity time series of the reference and hybrid systems for μ̄ = 2.2.", velocity(MU_2_2, C, false)),
    spec("fig13", "Fig. 13. A zoomed in plot of the angular velocity time series of the reference and hybrid systems for μ̄ = 2.2.", velocity(MU_2_2, C, true)),
    spec("figA23", "Fig. A.23. The angular velocity time series of the reference and hybrid systems for μ̄ = 1.2. Compare to Fig. 9.", velocity(MU_1_2, P, false)),
    spec("figA24", "Fig. A.24. A zoomed in plot of the angular velocity time series for μ̄ = 1.2. Compare to Fig. 10.", velocity(MU_1_2, P, true)),
    spec("figA26", "Fig. A.26. The angular velocity time series of the reference and hybrid systems for μ̄ = 2.2. Compare to Fig. 12.", velocity(MU_2_2, P, false)),
    spec("figA27", "Fig. A.27. A zoomed in plot of the angular velocity time series for μ̄ = 2.2. Compare to Fig. 13.", velocity(MU_2_2, P, true)),
    spec("fig11", "Fig. 11. The Poincaré Sections of the reference and hybrid systems for μ̄ = 1.2.", Draw::Section { case: MU_1_2, piece: C }),
    spec("fig14", "Fig. 14. The Poincaré Sections of the reference and hybrid systems for μ̄ = 2.2.", Draw::Section { case: MU_2_2, piece: C }),
    spec("fig21", "Fig. 21. The Poincaré Sections of the reference and hybrid systems for μ̄ = 1.2 and Ki = 10.", Draw::Section { case: MU_1_2_KI10, piece: C }),
    spec("figA25", "Fig. A.25. The Poincaré Sections of the reference and hybrid systems for μ̄ = 1.2. Compare to Fig. 11.", Draw::Section { case: MU_1_2, piece: P }),
    spec("figA28", "Fig. A.28. The Poincaré Sections of the reference and hybrid systems for μ̄ = 2.2. Compare to Fig. 14.", Draw::Section { case: MU_2_2, piece: P }),
    spec("figA29", "Fig. A.29. The Poincaré Sections for μ̄ = 1.2 and Ki = 10. Compare to Fig. 21.", Draw::Section { case: MU_1_2_KI10, piece: P }),
    spec("fig15", "Fig. 15. The error between λ1 and λ̂1 as a function of μ̄.", Draw::Error { measure: Measure::Lambda1, threshold: 0.2 }),
    spec("fig16", "Fig. 16. The error in the Lyapunov dimension as a function of μ̄.", Draw::Error { measure: Measure::Dimension, threshold: 0.4 }),
    spec("fig17", "Fig. 17. The error in the correlation exponent of the Poincaré Sections as a function of μ̄.", Draw::Error { measure: Measure::CorrelationExponent, threshold: 0.2 }),
    spec("fig18", "Fig. 18. The Lyapunov exponents for the reference and hybrid systems when Ki = 10.", Draw::Lambda { sweep: Sweep::Ki10, title: "Largest Lyapunov exponent, Ω = 1, Kᵢ = 10" }),
    spec("fig19", "Fig. 19. The E2h error as a function of Ki for multiple values of μ̄.", Draw::KiStudy { hybrid_only: true, starts: &[] }),
    spec("fig20", "Fig. 20. The E2 error as a function of Ki for multiple values of μ̄.", Draw::KiStudy { hybrid_only: false, starts: &FIG20_STARTS }),
    spec("basin", "Not in the paper: basins of attraction of the reference and hybrid pendulum over initial states, coloured by the attractor reached (Pn: period n forcing periods; +/−: direction of rotation; osc: oscillation).", Draw::Basin),
    spec("pid", "Not in the paper: the PI controller made PID, C(s) = (Kd s² + Kp s + Ki)/s, with the same actuator (deg Dc = 3, θc‴ eliminated by differentiating Eq. 24). Left: state-space λ₁ of the reference and the hybrid (±1σ dashed); right: err_λ₁ (Eq. 31).", Draw::Pid),
    spec("study_verdict", "Not in the paper: a design study of the paper's pendulum over μ̄ × Ki. Each point is coloured by the paper's case — both periodic, both chaotic (split at err_λ₁ = 0.2, Fig. 15's threshold), one of each (mismatch) — or undetermined/failed.", Draw::StudyVerdict),
    spec("study_basin", "Not in the paper: where the reference and hybrid pendulum at μ̄ = 1.114, started rigid at (θ0, θ0′), settle on periodic motions rotating the same way and where the opposite way (the paper's μ̄ = 1.114 finding), on a fine grid.", Draw::StudyBasin),
    spec("delay", "Not in the paper: λ₁ of the reference and the hybrid and err_λ₁ (Eq. 31) at μ̄ = 1.2 against the actuator delay τd (Padé approximant), without and with phase-lead compensation; dashed: the critical delays, past which the hybrid diverges (refused before integration, drawn as \"diverges\" on the panel's top edge).", Draw::Delay),
];

/// The spec of figure `id`.
pub fn spec_of(id: &str) -> Option<&'static FigureSpec> {
    FIGURES.iter().find(|f| f.id == id)
}

/// Every figure id, in the report's order.
pub fn figure_ids() -> impl Iterator<Item = &'static str> {
    FIGURES.iter().map(|f| f.id)
}

/// Resolve a user's figure name (`fig6`, `fig06`, `6`, `figA22`, `a22`,
/// `basin`, `PID`) to a registry id.
pub fn figure_id(name: &str) -> Option<&'static str> {
    let n = name.trim().to_ascii_lowercase();
    let n = n
        .strip_prefix("fig")
        .unwrap_or(&n)
        .trim_start_matches(['.', '_']);
    let key = if let Some(a) = n.strip_prefix('a') {
        format!("figA{a}")
    } else if n.starts_with(|c: char| c.is_ascii_digit()) {
        format!("fig{n:0>2}")
    } else {
        n.to_string()
    };
    figure_ids().find(|id| *id == key)
}

/// The studies needed for the figures in `only` (all if `None`). The full
/// comparisons and the DP5 check feed the numbers and claims of a complete
/// report, so they run only when every figure is wanted.
pub fn plan(only: Option<&BTreeSet<String>>) -> Plan {
    let mut plan = Plan::default();
    for f in FIGURES
        .iter()
        .filter(|f| only.is_none_or(|o| o.contains(f.id)))
    {
        f.draw.add_needs(&mut plan);
    }
    if only.is_none() {
        plan.comparisons = CASES.iter().map(|c| c.case).collect();
        plan.solver_check = true;
    }
    plan
}

/// Build every wanted figure whose data was computed, in the registry's order.
pub fn figures(rep: &Reproduction) -> Vec<FigureEntry> {
    FIGURES
        .iter()
        .filter(|f| rep.settings.wants(f.id))
        .filter_map(|f| draw::build(f, rep))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn e2_levels_are_split_by_large_gaps() {
        use super::draw::e2_levels;
        // 0.3, 0.9 and 1.3 with gaps of 0.6 and 0.4 > 15 % of 1.3: three levels.
        assert_eq!(e2_levels(&[0.9, 1.3, 1.31, 0.3, 1.3]), (false, 3));
        // Two clusters, increasing.
        assert_eq!(e2_levels(&[0.2, 0.25, 1.3, 1.31]), (true, 2));
        // Small steps never split: 0.1 < 15 % of 1.0.
        assert_eq!(e2_levels(&[1.0, 0.9, 0.8, 0.7]), (true, 1));
        assert_eq!(e2_levels(&[]), (true, 0));
    }

    #[test]
    fn figure_names_are_normalised() {
        assert_eq!(figure_id("fig6"), Some("fig06"));
        assert_eq!(figure_id("fig06"), Some("fig06"));
        assert_eq!(figure_id("6"), Some("fig06"));
        assert_eq!(figure_id("figA22"), Some("figA22"));
        assert_eq!(figure_id("a22"), Some("figA22"));
        assert_eq!(figure_id("basin"), Some("basin"));
        assert_eq!(figure_id("PID"), Some("pid"));
        assert_eq!(figure_id("fig99"), None);
        assert_eq!(figure_id("basins"), None);
    }

    #[test]
    fn ids_are_unique_and_every_case_is_in_the_table() {
        let ids: BTreeSet<&str> = figure_ids().collect();
        assert_eq!(ids.len(), FIGURES.len());
        for f in &FIGURES {
            let case = match f.draw {
                Draw::StateSpace { case, .. }
                | Draw::Velocity { case, .. }
                | Draw::Section { case, .. } => case,
                _ => continue,
            };
            assert!(CASES.iter().any(|c| c.case == case), "{}", f.id);
        }
    }

    #[test]
    fn the_plan_follows_the_wanted_figures() {
        let only = |ids: &[&str]| ids.iter().map(|s| s.to_string()).collect::<BTreeSet<_>>();
        let p = plan(Some(&only(&["fig08"])));
        assert_eq!(p.trajectories, vec![MU_1_114]);
        assert!(!p.sweep_ki3 && p.sections.is_empty() && p.comparisons.is_empty());
        let p = plan(Some(&only(&["fig17", "fig21"])));
        assert!(p.sweep_ki3 && p.sweep_ki3_nu && !p.sweep_ki10);
        assert_eq!(p.sections, vec![MU_1_2_KI10]);
        let p = plan(Some(&only(&["fig15"])));
        assert!(p.sweep_ki3 && !p.sweep_ki3_nu);
        let all = plan(None);
        assert_eq!(all.comparisons.len(), CASES.len());
        assert_eq!(all.ki_study, KI_STUDY.to_vec());
        assert_eq!(all.ki_initial_states, FIG20_STARTS.to_vec());
        assert!(plan(Some(&only(&["fig19"]))).ki_initial_states.is_empty());
        assert_eq!(all.ki_classify_at, Some(3.0));
        assert!(all.basin && all.pid && all.solver_check && all.sweep_ki10);
        assert_eq!(all.trajectories.len(), 5);
        assert_eq!(all.sections.len(), 3);
    }
}
