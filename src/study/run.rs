//! The design-study engine: every point of a [`StudySpec`]'s grid analysed as
//! a design-sweep point ([`analyse_point`] of both systems, `err_λ1`, the
//! interface at Ω) plus the measures the study asks for, journaled as it
//! completes, in parallel, and handed to a sink in index order.
//!
//! Points are processed in chunks of [`CHUNK`] consecutive indices, so memory
//! holds one chunk's results whatever the number of points; within a chunk
//! the reference analysis is shared between points whose reference is the
//! same (an axis over a gain, the actuator or the split does not change it).
//! Results do not depend on the thread count, on the chunking or on whether a
//! point was computed or read back from the journal.

use super::compare::{l2_errors_and_tracking, relative_error, CompareSettings, ComparisonCase};
use super::journal::StudyJournal;
use super::simulate::InitialState;
use super::spec::{AxisTarget, Measure, StudySpec};
use super::sweep::{analyse_point, par_map, PointFailure, PointOutcome, PointResult};
use crate::analysis::{correlation_exponent, CorrelationSettings, PeriodicComponent, RegimeKind};
use crate::error::{Error, Result};
use crate::models::registry::short;
use crate::models::{
    Coordinate, DuffingParameters, InterfaceError, ParameterValues, Parameters, SplitSystem,
};
use crate::system::System;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

/// Points processed (and held) at a time.
pub const CHUNK: usize = 256;

/// The interface's error at the forcing frequency (as [`InterfaceError`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct InterfaceAtOmega {
    /// Frequency `Ω`.
    pub omega: f64,
    /// `|T(iΩ)| − 1`.
    pub magnitude_error: f64,
    /// `arg T(iΩ)` in radians.
    pub phase_error: f64,
}

impl From<InterfaceError> for InterfaceAtOmega {
    fn from(e: InterfaceError) -> Self {
        InterfaceAtOmega {
            omega: e.omega,
            magnitude_error: e.magnitude_error,
            phase_error: e.phase_error,
        }
    }
}

impl From<InterfaceAtOmega> for InterfaceError {
    fn from(e: InterfaceAtOmega) -> Self {
        InterfaceError {
            omega: e.omega,
            magnitude_error: e.magnitude_error,
            phase_error: e.phase_error,
        }
    }
}

/// The RTHS tracking indicators J1–J3 at a point (as
/// [`TrackingIndicators`](crate::analysis::TrackingIndicators)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackingAtPoint {
    /// J1: tracking delay (time units), positive when the physical piece lags.
    pub j1_delay: f64,
    /// J2: normalised RMS tracking error, percent.
    pub j2_rms: f64,
    /// J3: normalised peak tracking error, percent.
    pub j3_peak: f64,
}

impl From<crate::analysis::TrackingIndicators> for TrackingAtPoint {
    fn from(t: crate::analysis::TrackingIndicators) -> Self {
        TrackingAtPoint {
            j1_delay: t.j1_delay,
            j2_rms: t.j2_rms,
            j3_peak: t.j3_peak,
        }
    }
}

/// One point of a study: its axis values and what was measured there.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyPoint {
    /// Index in the grid (the last axis varies fastest).
    pub index: usize,
    /// Axis values, in axis order.
    pub values: Vec<f64>,
    /// Reference system, or why it failed.
    pub reference: PointOutcome<PointResult>,
    /// Hybrid system, or why it failed (an unstable interface at these values, say).
    pub hybrid: PointOutcome<PointResult>,
    /// `err_λ1 = |λ1 − λ̂1| / |λ1|` (Eq. 31), when both ran.
    pub err_lambda1: Option<f64>,
    /// `err_dL` (Eq. 32), when both are chaotic and both `d_L` exist.
    pub err_dl: Option<f64>,
    /// Correlation exponents ν of the reference and hybrid (θ, θ′) sections
    /// (measure `err_nu`; `None` for a periodic orbit or a failed fit).
    pub correlation_exponents: Option<[Option<f64>; 2]>,
    /// `err_ν` (Eq. 33), when both are chaotic and both ν exist.
    pub err_nu: Option<f64>,
    /// `(E2, E2h)` at `l2_time` (Eqs. 27, 34), when measured, or why they failed.
    pub l2: Option<PointOutcome<[f64; 2]>>,
    /// Interface error at Ω, when the loop is valid.
    pub interface: Option<InterfaceAtOmega>,
    /// J1–J3 over `[0, l2_time]` (measure `tracking`), or why they failed.
    /// Absent from the JSON when not measured.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracking: Option<PointOutcome<TrackingAtPoint>>,
}

/// The paper's verdict at a point (Section 4), or why there is none.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Both periodic (Section 4.1).
    BothPeriodic,
    /// Both chaotic (Section 4.2).
    BothChaotic,
    /// One periodic, one chaotic (Section 4.3).
    Mismatch,
    /// A system could not be classified at this horizon.
    Undetermined,
    /// A system failed.
    Failed,
}

impl Verdict {
    /// Every verdict, in map-legend order.
    pub const ALL: [Verdict; 5] = [
        Verdict::BothPeriodic,
        Verdict::BothChaotic,
        Verdict::Mismatch,
        Verdict::Undetermined,
        Verdict::Failed,
    ];

    /// Its name in `study.csv`.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::BothPeriodic => "both_periodic",
            Verdict::BothChaotic => "both_chaotic",
            Verdict::Mismatch => "mismatch",
            Verdict::Undetermined => "undetermined",
            Verdict::Failed => "failed",
        }
    }
}

impl StudyPoint {
    /// The verdict of the two classifications.
    pub fn verdict(&self) -> Verdict {
        match (&self.reference, &self.hybrid) {
            (Ok(r), Ok(h)) => match ComparisonCase::of(r.classification, h.classification) {
                ComparisonCase::PeriodicPeriodic => Verdict::BothPeriodic,
                ComparisonCase::ChaoticChaotic => Verdict::BothChaotic,
                ComparisonCase::Mixed => Verdict::Mismatch,
                ComparisonCase::Undetermined => Verdict::Undetermined,
            },
            _ => Verdict::Failed,
        }
    }

    /// The failures at this point: `(part, failure)` with part `reference`,
    /// `hybrid`, `l2` or `tracking`.
    pub fn failures(&self) -> Vec<(&'static str, &PointFailure)> {
        let mut out = Vec::new();
        if let Err(e) = &self.reference {
            out.push(("reference", e));
        }
        if let Err(e) = &self.hybrid {
            out.push(("hybrid", e));
        }
        if let Some(Err(e)) = &self.l2 {
            out.push(("l2", e));
        }
        if let Some(Err(e)) = &self.tracking {
            out.push(("tracking", e));
        }
        out
    }
}

/// Which points a run computes: shard `index` of `count` takes the grid
/// points `k` with `k mod count = index − 1` (1-based `index`, as Slurm's
/// array task ids). `1/1` is the whole study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 1-based shard number.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl Shard {
    /// The whole study.
    pub const ALL: Shard = Shard { index: 1, count: 1 };

    /// `I/N` with `1 ≤ I ≤ N`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for anything else.
    pub fn parse(text: &str) -> Result<Shard> {
        let bad = || Error::invalid("shard", text, "I/N with 1 <= I <= N, e.g. 2/8");
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if index == 0 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// Whether point `k` belongs to this shard.
    pub fn owns(self, k: usize) -> bool {
        k % self.count == self.index - 1
    }

    /// Number of the `points` grid points this shard owns.
    pub fn len(self, points: usize) -> usize {
        (points + self.count - self.index) / self.count
    }

    /// Whether the shard owns no point of a `points`-point grid.
    pub fn is_empty(self, points: usize) -> bool {
        self.len(points) == 0
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// A study point's inputs: parameters, initial state and explicit
/// hybrid-state components `(k, value)`.
#[derive(Debug, Clone, PartialEq)]
pub struct PointInputs<M> {
    /// The model's parameters at the point.
    pub parameters: M,
    /// Initial state of both systems.
    pub initial: InitialState,
    /// Hybrid-state components set by an axis (the rest start rigid).
    pub hybrid_state: Vec<(usize, f64)>,
}

/// The model's base parameters: defaults, then the study's `[parameters]`.
///
/// # Errors
/// An unknown name.
pub fn base_parameters<M: SplitSystem>(spec: &StudySpec) -> Result<M> {
    let mut p = M::default();
    for (name, v) in &spec.parameters {
        p.set_value(name, v)?;
    }
    Ok(p)
}

/// The inputs of point `index`. Parameter values are range-checked (the
/// grid is the user's input); an unstable interface is the point's failure, later.
///
/// # Errors
/// [`Error::InvalidParameter`] for a value out of its range, naming the axis.
pub fn point_inputs<M: SplitSystem>(
    spec: &StudySpec,
    base: &M,
    index: usize,
) -> Result<PointInputs<M>> {
    let mut inputs = PointInputs {
        parameters: *base,
        initial: spec.initial.clone(),
        hybrid_state: Vec::new(),
    };
    for (axis, i) in spec.axes.iter().zip(spec.positions_of(index)) {
        let v = axis.values[i];
        match axis.target(&spec.model)? {
            AxisTarget::Parameter(name) => {
                inputs.parameters.set_value(&name, &axis.value(i))?;
                if let Some(s) = M::spec(&name) {
                    s.check(v)?;
                }
            }
            AxisTarget::Theta0 => inputs.initial.theta0 = v,
            AxisTarget::Omega0 => inputs.initial.omega0 = v,
            AxisTarget::HybridState(k) => inputs.hybrid_state.push((k, v)),
        }
    }
    inputs.parameters.validate_ranges()?;
    inputs.initial.validate()?;
    Ok(inputs)
}

/// The hybrid's initial state: rigid at `initial`, with the axis components set.
fn hybrid_initial<H: crate::models::RigidStart>(
    h: &H,
    initial: &InitialState,
    components: &[(usize, f64)],
) -> Result<Vec<f64>> {
    let mut y = initial.hybrid(h)?;
    for &(k, v) in components {
        let dim = y.len();
        let slot = y.get_mut(k).ok_or_else(|| {
            Error::invalid(
                "axis",
                format!("hybrid_state[{k}]"),
                format!("a component below the hybrid's dimension {dim}"),
            )
        })?;
        *slot = v;
    }
    Ok(y)
}

/// The correlation exponent ν of a (position, velocity) section, periodic in
/// the position when it is an angle; `None` when no scaling region fits.
fn section_nu(section: &[[f64; 2]], coordinate: Coordinate) -> Option<f64> {
    let settings = CorrelationSettings {
        periodic: match coordinate {
            Coordinate::Angle => vec![PeriodicComponent::angle(0)],
            Coordinate::Length => Vec::new(),
        },
        ..CorrelationSettings::default()
    };
    correlation_exponent(section, &settings).ok()?.value()
}

/// Analyse one point: both systems with [`analyse_point`] (every exponent
/// with measure `spectrum`, else the leading two), `err_λ1` (Eq. 31), the
/// interface at Ω, and what the measures add: `err_dL` (Eq. 32) and `err_ν`
/// (Eq. 33) where both are chaotic, `E2`/`E2h` (Eqs. 27, 34) and J1–J3 from
/// one [`l2_errors_and_tracking`] run, as `compare`.
/// `reference` supplies the reference's analysis (shared between points
/// with the same reference). Sections are dropped from the result.
pub fn analyse_study_point<M: SplitSystem>(
    spec: &StudySpec,
    index: usize,
    inputs: &PointInputs<M>,
    reference: &dyn Fn() -> PointOutcome<PointResult>,
) -> StudyPoint {
    let run = &spec.run;
    let p = &inputs.parameters;
    let mut settings = run.point_settings();
    let spectrum = run.measures(Measure::Spectrum);
    let reference = reference();
    let hybrid = p
        .hybrid()
        .and_then(|h| {
            let y0 = hybrid_initial(&h, &inputs.initial, &inputs.hybrid_state)?;
            if spectrum {
                settings.exponents = h.dim();
            }
            analyse_point(&h, &y0, &settings)
        })
        .map_err(PointFailure::from);
    let both_chaotic = matches!((&reference, &hybrid), (Ok(r), Ok(h))
        if r.classification == RegimeKind::Chaotic && h.classification == RegimeKind::Chaotic);
    let err_lambda1 = super::sweep::err_lambda1(&reference, &hybrid);
    let err_dl = match (&reference, &hybrid) {
        (Ok(r), Ok(h)) if both_chaotic && run.measures(Measure::ErrDl) => r
            .lyapunov_dimension
            .zip(h.lyapunov_dimension)
            .map(|(a, b)| relative_error(a, b)),
        _ => None,
    };
    let coordinate = p.layout().coordinate;
    let correlation_exponents = run.measures(Measure::ErrNu).then(|| {
        let nu = |r: &PointOutcome<PointResult>| {
            r.as_ref().ok().and_then(|r| {
                (r.classification != RegimeKind::Periodic)
                    .then(|| section_nu(&r.section, coordinate))
                    .flatten()
            })
        };
        [nu(&reference), nu(&hybrid)]
    });
    let err_nu = correlation_exponents
        .and_then(|[a, b]| a.zip(b))
        .filter(|_| both_chaotic)
        .map(|(a, b)| relative_error(a, b));
    // One run to `l2_time` gives E2, E2h and J1–J3, as in `compare`.
    let wants_l2 = run.measures(Measure::E2) || run.measures(Measure::E2h);
    let wants_tracking = run.measures(Measure::Tracking);
    let l2_and_tracking = (wants_l2 || wants_tracking).then(|| {
        let initial = p.hybrid().and_then(|h| {
            Ok(InitialState {
                hybrid: Some(hybrid_initial(&h, &inputs.initial, &inputs.hybrid_state)?),
                ..inputs.initial.clone()
            })
        })?;
        let settings = CompareSettings {
            solver: run.solver,
            tolerances: run.tolerances,
            initial,
            l2_time: run.l2_time,
            ..CompareSettings::default()
        };
        let (e2, e2h, tracking) = l2_errors_and_tracking(p, &settings)?;
        Ok::<_, Error>(([e2, e2h], TrackingAtPoint::from(tracking)))
    });
    let l2_and_tracking = l2_and_tracking.map(|r| r.map_err(PointFailure::from));
    let l2 = wants_l2
        .then(|| l2_and_tracking.clone().map(|r| r.map(|(l2, _)| l2)))
        .flatten();
    let tracking = wants_tracking
        .then(|| l2_and_tracking.map(|r| r.map(|(_, t)| t)))
        .flatten();
    let interface = p
        .interface()
        .ok()
        .map(|i| i.error_at(p.forcing_frequency()).into());
    let strip = |r: PointOutcome<PointResult>| {
        r.map(|mut r| {
            r.section = Vec::new();
            r.section_full = Vec::new();
            r
        })
    };
    StudyPoint {
        index,
        values: spec.values_of(index),
        reference: strip(reference),
        hybrid: strip(hybrid),
        err_lambda1,
        err_dl,
        correlation_exponents,
        err_nu,
        l2,
        interface,
        tracking,
    }
}

/// The reference's analysis at `inputs` (every exponent with `spectrum`).
fn analyse_reference<M: SplitSystem>(
    spec: &StudySpec,
    inputs: &PointInputs<M>,
) -> PointOutcome<PointResult> {
    let system = inputs.parameters.reference()?;
    let mut settings = spec.run.point_settings();
    if spec.run.measures(Measure::Spectrum) {
        settings.exponents = system.dim();
    }
    Ok(analyse_point(
        &system,
        &inputs.initial.reference(),
        &settings,
    )?)
}

/// The reference's analysis at `inputs` as a study point holds it (sections dropped).
pub fn reference_outcome<M: SplitSystem>(
    spec: &StudySpec,
    inputs: &PointInputs<M>,
) -> PointOutcome<PointResult> {
    analyse_reference(spec, inputs).map(|mut r| {
        r.section = Vec::new();
        r.section_full = Vec::new();
        r
    })
}

/// What the reference depends on at a point: the registry parameters that
/// affect it and its initial state (the key of the shared analyses).
fn reference_key<M: SplitSystem>(inputs: &PointInputs<M>) -> String {
    let values: Vec<f64> = M::specs()
        .iter()
        .filter(|s| s.affects_reference)
        .filter_map(|s| inputs.parameters.get(s.name))
        .collect();
    serde_json::to_string(&(values, inputs.initial.reference())).unwrap_or_default()
}

/// Journal and interrupt of a study run.
#[derive(Debug, Clone, Copy, Default)]
pub struct StudyControl<'a> {
    /// Completed points: read back instead of recomputed, and appended as they finish.
    pub journal: Option<&'a StudyJournal>,
    /// Set to stop: no new point starts; the run returns [`Error::Interrupted`]
    /// once the points in flight are journaled.
    pub interrupt: Option<&'a AtomicBool>,
}

/// Check the whole study before any point runs: the spec
/// ([`StudySpec::validate`]), every point's inputs (the grid is the user's
/// input), and what would make every point fail alike.
///
/// The last is checked at each point: the run's horizon against its
/// transient and QR interval ([`PointSettings::validate`](super::sweep::PointSettings::validate),
/// which depends on the forcing period), the hybrid's construction (its
/// interface's realisation and stability, the delay model) and its initial
/// state (`[initial]`, `hybrid_state[k]` axes against its dimension). A
/// study is refused only when this fails at **every** point, with the first
/// point's reason: a failure at some values (an unstable interface at high
/// gains) is those points' result, which the study reports.
///
/// # Errors
/// The first point whose values are out of range, naming the point; the
/// first point's failure when every point fails.
pub fn check_study(spec: &StudySpec) -> Result<()> {
    with_study_model(spec, CheckAll)
}

/// Whether point `inputs` can run: its horizon, its hybrid and the hybrid's start.
fn check_point<M: SplitSystem>(spec: &StudySpec, inputs: &PointInputs<M>) -> Result<()> {
    let reference = inputs.parameters.reference()?;
    let period = reference.forcing_period().unwrap_or(f64::NAN);
    spec.run.point_settings().validate(period)?;
    let hybrid = inputs.parameters.hybrid()?;
    hybrid_initial(&hybrid, &inputs.initial, &inputs.hybrid_state).map(|_| ())
}

struct CheckAll;

/// A computation generic over the study's model.
pub trait ModelTask {
    /// Its result.
    type Output;
    /// Run it for model `M`.
    ///
    /// # Errors
    /// The task's.
    fn run<M: SplitSystem>(self, spec: &StudySpec) -> Result<Self::Output>;
}

impl ModelTask for CheckAll {
    type Output = ();
    fn run<M: SplitSystem>(self, spec: &StudySpec) -> Result<()> {
        spec.validate()?;
        let base: M = base_parameters(spec)?;
        let mut first_failure = None;
        let mut one_runs = false;
        for k in 0..spec.points() {
            let inputs = point_inputs(spec, &base, k).map_err(|e| in_point(spec, k, e))?;
            if !one_runs {
                match check_point(spec, &inputs) {
                    Ok(()) => one_runs = true,
                    Err(e) => {
                        first_failure.get_or_insert(e);
                    }
                }
            }
        }
        match first_failure {
            Some(e) if !one_runs => Err(e),
            _ => Ok(()),
        }
    }
}

/// An error of point `k`'s inputs, with the point's axis values in its name.
fn in_point(spec: &StudySpec, k: usize, e: Error) -> Error {
    match e {
        Error::InvalidParameter {
            name,
            value,
            expected,
        } => {
            let at: Vec<String> = spec
                .axes
                .iter()
                .zip(spec.values_of(k))
                .map(|(a, v)| format!("{} = {}", a.name, short(v)))
                .collect();
            Error::InvalidParameter {
                name: format!("{name} (study point {k}: {})", at.join(", ")),
                value,
                expected,
            }
        }
        e => e,
    }
}

/// Run `task` for the study's model.
///
/// # Errors
/// An unknown model, or the task's.
pub fn with_study_model<T: ModelTask>(spec: &StudySpec, task: T) -> Result<T::Output> {
    match spec.model.as_str() {
        m if m == <Parameters as SplitSystem>::MODEL => task.run::<Parameters>(spec),
        m if m == <DuffingParameters as SplitSystem>::MODEL => task.run::<DuffingParameters>(spec),
        other => Err(crate::models::model_info(other)
            .err()
            .unwrap_or(Error::Config {
                reason: format!("model `{other}` has no study engine"),
            })),
    }
}

struct RunShard<'a> {
    shard: Shard,
    control: StudyControl<'a>,
    progress: &'a (dyn Fn(usize, usize) + Sync),
    sink: &'a mut dyn FnMut(StudyPoint) -> Result<()>,
}

impl ModelTask for RunShard<'_> {
    type Output = ();
    fn run<M: SplitSystem>(self, spec: &StudySpec) -> Result<()> {
        let base: M = base_parameters(spec)?;
        let total = self.shard.len(spec.points());
        let indices: Vec<usize> = (0..spec.points()).filter(|&k| self.shard.owns(k)).collect();
        let done = std::sync::atomic::AtomicUsize::new(0);
        let control = self.control;
        for chunk in indices.chunks(CHUNK) {
            let shared: Mutex<HashMap<String, Arc<OnceLock<PointOutcome<PointResult>>>>> =
                Mutex::new(HashMap::new());
            let results = par_map(
                chunk,
                |&k| -> Option<Result<StudyPoint>> {
                    let journaled = control.journal.map(|j| j.get::<StudyPoint>(k));
                    let point = match journaled {
                        Some(Ok(Some(p))) => p,
                        Some(Err(e)) => return Some(Err(journal_error(e))),
                        _ if control.interrupt.is_some_and(|f| f.load(Ordering::SeqCst)) => {
                            return None
                        }
                        _ => {
                            let inputs = match point_inputs(spec, &base, k) {
                                Ok(i) => i,
                                Err(e) => return Some(Err(in_point(spec, k, e))),
                            };
                            let cell = {
                                let mut map = shared.lock().unwrap_or_else(|e| e.into_inner());
                                Arc::clone(map.entry(reference_key(&inputs)).or_default())
                            };
                            let reference = || {
                                cell.get_or_init(|| analyse_reference(spec, &inputs))
                                    .clone()
                            };
                            let p = analyse_study_point(spec, k, &inputs, &reference);
                            if let Some(j) = control.journal {
                                if let Err(e) = j.record(k, &p) {
                                    return Some(Err(journal_error(e)));
                                }
                            }
                            p
                        }
                    };
                    (self.progress)(done.fetch_add(1, Ordering::Relaxed) + 1, total);
                    Some(Ok(point))
                },
                &|_, _| {},
            );
            let mut points = Vec::with_capacity(results.len());
            for r in results {
                match r {
                    None => return Err(Error::Interrupted),
                    Some(r) => points.push(r?),
                }
            }
            for p in points {
                (self.sink)(p)?;
            }
        }
        Ok(())
    }
}

fn journal_error(e: super::checkpoint::JournalError) -> Error {
    let path = match &e {
        super::checkpoint::JournalError::Io { path, .. } => path.clone(),
        _ => Default::default(),
    };
    Error::Output {
        path,
        reason: e.to_string(),
    }
}

/// Run the points of `shard`, in parallel on the current rayon pool, and
/// hand them to `sink` in index order. Journaled points are read back, the
/// others computed and journaled as they finish. `progress(done, total)`
/// counts the shard's points.
///
/// # Errors
/// Bad inputs (see [`check_study`]), [`Error::Interrupted`], journal failures, the sink's.
pub fn run_study(
    spec: &StudySpec,
    shard: Shard,
    control: StudyControl<'_>,
    progress: &(dyn Fn(usize, usize) + Sync),
    sink: &mut dyn FnMut(StudyPoint) -> Result<()>,
) -> Result<()> {
    check_study(spec)?;
    with_study_model(
        spec,
        RunShard {
            shard,
            control,
            progress,
            sink,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::RigidStart;
    use crate::study::spec::{Axis, RunSpec};

    fn spec(axes: Vec<Axis>, measures: Vec<Measure>) -> StudySpec {
        StudySpec {
            model: "pendulum".into(),
            parameters: vec![("mu_bar".into(), 0.7.into())],
            initial: InitialState::default(),
            axes,
            run: RunSpec {
                t_end: 400.0,
                transient: 100.0,
                measures,
                ..RunSpec::default()
            },
        }
    }

    #[test]
    fn shards_partition_the_grid() {
        for n in 1..5 {
            let mut seen = [0; 11];
            for i in 1..=n {
                let s = Shard { index: i, count: n };
                let owned: Vec<usize> = (0..11).filter(|&k| s.owns(k)).collect();
                assert_eq!(owned.len(), s.len(11), "{s}");
                owned.iter().for_each(|&k| seen[k] += 1);
            }
            assert!(seen.iter().all(|&c| c == 1));
        }
        assert_eq!(Shard::parse("2/3").unwrap(), Shard { index: 2, count: 3 });
        for bad in ["0/3", "4/3", "1", "a/b", "1/0"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_study_point_is_a_design_sweep_point() {
        // A 1-D study over k_d equals design_sweep over the same values.
        let values = vec![0.0, 0.2];
        let s = spec(
            vec![Axis::numbers("k_d", values.clone())],
            vec![Measure::Lambda1, Measure::Interface],
        );
        let mut points = Vec::new();
        run_study(
            &s,
            Shard::ALL,
            StudyControl::default(),
            &|_, _| {},
            &mut |p| {
                points.push(p);
                Ok(())
            },
        )
        .unwrap();
        let base = Parameters {
            mu_bar: 0.7,
            ..Parameters::default()
        };
        let sweep = crate::study::design::design_sweep(
            &base,
            "k_d",
            &values,
            &s.run.point_settings(),
            &InitialState::default(),
            &|_, _| {},
        )
        .unwrap();
        for (p, d) in points.iter().zip(&sweep.points) {
            assert_eq!(p.values, [d.value]);
            assert_eq!(
                p.hybrid.as_ref().unwrap().exponents,
                d.hybrid.as_ref().unwrap().exponents
            );
            assert_eq!(
                p.reference.as_ref().unwrap().exponents,
                d.reference.as_ref().unwrap().exponents
            );
            assert_eq!(p.err_lambda1, d.err_lambda1);
            assert_eq!(p.interface.map(InterfaceError::from), d.interface);
            assert_eq!(p.verdict(), Verdict::BothPeriodic);
        }
    }

    #[test]
    fn out_of_range_values_are_refused_naming_the_point() {
        let s = spec(
            vec![Axis::numbers("k_d", vec![0.1, -1.0])],
            vec![Measure::Lambda1],
        );
        let e = check_study(&s).unwrap_err().to_string();
        assert!(e.contains("study point 1: k_d = -1"), "{e}");
    }

    #[test]
    fn hybrid_state_axis_sets_one_component() {
        let p = Parameters::default();
        let h = p.hybrid().unwrap();
        let y = hybrid_initial(&h, &InitialState::default(), &[(4, 0.25)]).unwrap();
        let mut rigid = h.rigid_start(0.0, 0.0);
        rigid[4] = 0.25;
        assert_eq!(y, rigid);
        assert!(hybrid_initial(&h, &InitialState::default(), &[(9, 0.0)]).is_err());
    }
}
