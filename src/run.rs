//! The headless run loop: steps, series rows, frames, checkpoints and progress.

use crate::breakdown::{breakdown, Checked, EnergyBudget};
use crate::cpu::reduce::velocities_at;
use crate::engine::{make_engine, Backend, Engine};
use crate::gpu::context::GpuError;
use crate::math::Dim;
use crate::output::checkpoint::{Checkpoint, CheckpointError};
use crate::output::frames::{Frame, FrameFormat};
use crate::output::series::SeriesWriter;
use crate::scene::{SceneError, Setup};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    #[error("{path}: {source}")]
    Io { path: String, source: std::io::Error },
    /// Inputs that do not fit together (a checkpoint of another scene, a bad option).
    #[error("{0}")]
    Input(String),
    /// SIGINT or SIGTERM: the state at the start of `step` is in the checkpoint.
    #[error("interrupted at step {step}; the run so far is kept: continue with --resume {checkpoint}")]
    Interrupted { step: u64, checkpoint: String },
    /// The physics or the numerics broke down; the last good state is in the checkpoint.
    #[error("step {step}: {what}; likely cause: {cause}. The last good state (step {good}) is in {checkpoint}")]
    Unstable { step: u64, what: String, cause: String, good: u64, checkpoint: String },
    #[error(transparent)]
    Gpu(#[from] GpuError),
    #[error("step {step}: {source}. The last good state (step {good}) is in {checkpoint}: --resume continues from it (with --backend cpu if the GPU cannot)")]
    GpuFailed { step: u64, source: GpuError, good: u64, checkpoint: String },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io { path: path.display().to_string(), source }
}

/// Set by the SIGINT/SIGTERM handler; the run loop checkpoints and stops at the next step.
pub static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Where a failed run falls back to: the last good state written to `path`, or the scene itself
/// when no output interval had passed; (its step, where it is).
fn fall_back<D: Dim>(last_good: &Option<Checkpoint<D>>, path: &Path, start: u64) -> Result<(u64, String), RunError> {
    match last_good {
        Some(c) => {
            c.save(path)?;
            Ok((c.step, path.display().to_string()))
        }
        None => Ok((start, "the scene itself (no output interval had passed)".to_string())),
    }
}

/// What went wrong in a state, if anything, against the scene's limits: (what, likely cause).
fn judge<D: Dim>(
    m: &crate::model::Model<D>,
    o: &crate::cpu::Observation<D>,
    p: &crate::state::Particles<D>,
    contacts: &crate::cpu::ContactState<D>,
    max_overlap: f64,
    energy: Option<&EnergyBudget<D>>,
) -> Option<(String, String)> {
    breakdown(&Checked { observation: o, particles: p, contacts, domain: &m.domain, walls: &m.walls, max_overlap, energy, rigid: m.cd().is_some() })
}

pub struct RunOptions {
    pub out: PathBuf,
    pub frames: FrameFormat,
    pub resume: Option<PathBuf>,
    pub backend: Backend,
}

/// What a finished run reports.
#[derive(Clone, Debug)]
pub struct RunSummary {
    pub backend: String,
    pub n_particles: usize,
    pub steps: u64,
    pub wall_seconds: f64,
}

impl RunSummary {
    pub fn particle_steps_per_second(&self) -> f64 {
        self.n_particles as f64 * self.steps as f64 / self.wall_seconds.max(1e-12)
    }
}

/// An engine for the setup, fresh or continued from `resume` (checked against the scene).
pub fn engine<D: Dim>(setup: Setup<D>, resume: Option<&Path>, backend: Backend) -> Result<Box<dyn Engine<D>>, RunError> {
    let Some(path) = resume else {
        return Ok(make_engine(backend, setup.model, setup.particles, 0, &setup.history)?);
    };
    if setup.model.integrator == crate::model::Integrator::Gear {
        return Err(RunError::Input(format!(
            "{}: a time.integrator = \"gear\" run cannot be resumed: the checkpoint keeps no derivative history \
             (run it again, or resume with leap-frog)",
            path.display()
        )));
    }
    let c = Checkpoint::<D>::load(path)?;
    let where_ = path.display();
    if c.particles.len() != setup.particles.len() || c.particles.id != setup.particles.id {
        return Err(RunError::Input(format!(
            "{where_}: holds {} particles, the scene {}: not a checkpoint of this scene",
            c.particles.len(),
            setup.particles.len()
        )));
    }
    if c.dt.to_bits() != setup.model.dt.to_bits() {
        return Err(RunError::Input(format!(
            "{where_}: written with dt = {} s, the scene gives {} s",
            c.dt, setup.model.dt
        )));
    }
    if c.step > setup.plan.n_steps {
        return Err(RunError::Input(format!(
            "{where_}: is at step {}, past the scene's end ({} steps)",
            c.step, setup.plan.n_steps
        )));
    }
    if c.walls.len() != setup.model.walls.len() || c.history.wall_pairs.iter().any(|&[_, w]| w as usize >= setup.model.walls.len()) {
        return Err(RunError::Input(format!("{where_}: has other walls than the scene")));
    }
    let mut model = setup.model;
    model.walls = c.walls;
    Ok(make_engine(backend, model, c.particles, c.step, &c.history)?)
}

/// Runs a validated scene to its end. Nothing is written before the inputs are checked.
pub fn run<D: Dim>(setup: Setup<D>, opts: &RunOptions) -> Result<RunSummary, RunError> {
    let plan = setup.plan;
    let n_walls = setup.model.walls.len();
    let gradings = setup.gradings.clone();
    let servo = setup.servo.clone();
    let wall_margin = setup.wall_margin;
    let region = setup.region;
    for w in &setup.warnings {
        eprintln!("sable: warning: {w}");
    }
    let mut e = engine(setup, opts.resume.as_deref(), opts.backend)?;
    let start = e.step_index();
    let (dt, gravity) = (e.model().dt, e.model().gravity);
    let frames_dir = opts.out.join("frames");
    std::fs::create_dir_all(&frames_dir).map_err(io(&frames_dir))?;
    if !gradings.is_empty() {
        crate::output::grading::write(&opts.out, &gradings, D::DIM).map_err(io(&opts.out))?;
    }
    let series_path = opts.out.join("series.csv");
    let mut series = SeriesWriter::open::<D>(&series_path, n_walls, opts.resume.is_some()).map_err(io(&series_path))?;
    let checkpoint_path = opts.out.join("checkpoint.bin");

    let interactive = std::io::stderr().is_terminal();
    let bar = interactive.then(|| {
        let b = indicatif::ProgressBar::new(plan.n_steps);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} steps {elapsed_precise} eta {eta} {msg}")
                .expect("valid template"),
        );
        b.set_position(start);
        b
    });
    let clock = Instant::now();
    let mut last_good: Option<Checkpoint<D>> = None;
    let mut budget: Option<EnergyBudget<D>> = None;
    let mut cap_reported = false;
    // The loop; a GPU failure inside it (device lost, out of memory) falls back to the last good
    // state below.
    let outcome = (|| -> Result<(), RunError> {
        loop {
            let step = e.step_index();
            let interval = step / plan.output_every;
            let on_output = step % plan.output_every == 0;
            let on_checkpoint = step == plan.n_steps
                || (on_output && step != start && plan.checkpoint_every.is_some_and(|k| interval % k == 0));
            if INTERRUPTED.load(std::sync::atomic::Ordering::Relaxed) {
                Checkpoint::new(step, dt, e.snapshot()?, e.history()?, e.model().walls.clone()).save(&checkpoint_path)?;
                return Err(RunError::Interrupted { step, checkpoint: checkpoint_path.display().to_string() });
            }
            // Each output step keeps the state it starts from: to end there (stop criterion), or to
            // fall back to if the next output finds the state broken.
            let stop_check = plan.stop_kinetic_energy.is_some() && on_output && step != start;
            let start_of_step = if on_checkpoint || on_output {
                Some(Checkpoint::new(step, dt, e.snapshot()?, e.history()?, e.model().walls.clone()))
            } else {
                None
            };
            if on_checkpoint {
                start_of_step.as_ref().expect("taken above").save(&checkpoint_path)?;
            }
            e.compute_forces()?;
            // A position gone non-finite shows in the displacement the rebuild check reads every
            // step: the run stops then, not at the next output.
            if !e.displacement().is_finite() {
                let (o, p, contacts) = (e.observe()?, e.snapshot()?, e.contact_state()?);
                let (what, cause) = judge(e.model(), &o, &p, &contacts, plan.max_overlap_ratio, None)
                    .unwrap_or_else(|| ("a position is not finite".into(), "a time step too large for the stiffness".into()));
                let (good, checkpoint) = fall_back(&last_good, &checkpoint_path, start)?;
                return Err(RunError::Unstable { step, what, cause, good, checkpoint });
            }
            // Contact dynamics: a diverged solve stops the run before its impulses move anything; a
            // capped one is said once (series.csv counts them all).
            if let Some(r) = e.cd_report() {
                if r.diverged() {
                    let relaxation = e.model().cd().and_then(|cd| cd.relaxation);
                    let (good, checkpoint) = fall_back(&last_good, &checkpoint_path, start)?;
                    return Err(RunError::Unstable {
                        step,
                        what: format!("the CD solve diverged (residual {:.3e} after {} iterations)", r.residual, r.iterations),
                        cause: match relaxation {
                            Some(w) => format!("cd.relaxation = {w} is above the network's stability limit: lower it, or leave it out for the rule ω = 1/max(z_i, z_j)"),
                            None => "an iteration that does not contract on this network: report it, with the scene".into(),
                        },
                        good,
                        checkpoint,
                    });
                }
                if r.capped && !cap_reported {
                    cap_reported = true;
                    eprintln!(
                        "sable: warning: step {step}: the CD solve reached cd.max_iterations = {} with the force error \
                         bound at {:.2e} and the residual at {:.2e} (cd.tolerance = {:e}): its forces are not converged \
                         (later capped steps are counted in series.csv's cd_capped); raise cd.max_iterations or lower time.dt",
                        r.iterations,
                        r.error,
                        r.residual,
                        e.model().cd().map_or(0.0, |cd| cd.tolerance)
                    );
                }
            }
            let mut at_rest = false;
            let servo_due = servo.as_ref().is_some_and(|sv| step % sv.interval == 0);
            let observed = if servo_due || on_output { Some(e.observe()?) } else { None };
            // Servo walls: new velocities from the forces on them, every `interval` steps.
            let mut stress_reached = servo.is_none();
            if let (Some(sv), Some(o)) = (&servo, &observed) {
                let mut walls = e.model().walls.clone();
                let contacts_per_grain = 2.0 * o.n_contacts as f64 / o.n_particles.max(1) as f64;
                stress_reached = sv.update(&e.model().domain, &mut walls, &o.wall_force, contacts_per_grain, o.time) < sv.tolerance;
                if servo_due {
                    e.set_walls(walls);
                }
            }
            // A resumed run's first step was written by the run that made the checkpoint.
            if let Some(o) = observed.filter(|_| on_output && !(step == start && opts.resume.is_some())) {
                let p = e.snapshot()?;
                let closed = servo.is_none() && e.model().walls.iter().all(|w| w.velocity == D::zero());
                if closed && budget.is_none() {
                    budget = Some(EnergyBudget::new(step, &o, &p, gravity, &e.model().domain));
                }
                let contacts = e.contact_state()?;
                let m = e.model();
                if let Some((what, cause)) = judge(m, &o, &p, &contacts, plan.max_overlap_ratio, budget.as_ref()) {
                    let (good, checkpoint) = fall_back(&last_good, &checkpoint_path, start)?;
                    return Err(RunError::Unstable { step, what, cause, good, checkpoint });
                }
                let measured = crate::measure::measure(&p, &m.domain, &m.walls, o.time, &contacts, wall_margin, region);
                series.write(&o, &measured).map_err(io(&series_path))?;
                let still = plan.stop_kinetic_energy.is_none_or(|ke| o.ke_trans + o.ke_rot < ke);
                at_rest = step != start && (stop_check || servo.is_some()) && still && stress_reached;
                let (v, w) = velocities_at(&p, gravity, e.model().velocity_lag(step));
                let frame = Frame::<D> {
                    id: &p.id,
                    position: &p.position,
                    radius: &p.radius,
                    velocity: &v,
                    angular_velocity: &w,
                    force: &p.force,
                };
                let stem = frames_dir.join(format!("{interval:06}"));
                frame.write(opts.frames, &stem).map_err(io(&stem))?;
                if opts.frames == FrameFormat::Vtu {
                    let path = frames_dir.join(format!("{interval:06}_contacts.vtu"));
                    crate::output::frames::write_network_vtu(&path, &p, &e.model().domain, &contacts).map_err(io(&path))?;
                }
                if step == plan.n_steps || at_rest {
                    let path = opts.out.join("forces.csv");
                    let distribution = crate::measure::forces::normal_force_distribution(&p, &e.model().domain, &contacts, 0.1, 5.0);
                    crate::output::forces::write(&path, &distribution).map_err(io(&path))?;
                }
                let msg = format!(
                    "t = {:.4e} s, {} contacts, ke = {:.3e} J, max overlap {:.2e}, p = {:.3e} Pa",
                    o.time, o.n_contacts, o.ke_trans + o.ke_rot, o.max_overlap_ratio, measured.pressure
                );
                match &bar {
                    Some(b) => {
                        b.set_position(step);
                        b.set_message(msg);
                    }
                    None => eprintln!("step {step}/{}: {msg}", plan.n_steps),
                }
            }
            if on_output {
                last_good = start_of_step.clone();
            }
            if at_rest {
                start_of_step.expect("taken above").save(&checkpoint_path)?;
                eprintln!("sable: at rest{} at step {step}: stopped", if servo.is_some() { " at the imposed stress" } else { "" });
                break;
            }
            if step == plan.n_steps {
                break;
            }
            e.integrate()?;
        }
        Ok(())
    })();
    if let Err(RunError::Gpu(source)) = outcome {
        let (good, checkpoint) = fall_back(&last_good, &checkpoint_path, start)?;
        return Err(RunError::GpuFailed { step: e.step_index(), source, good, checkpoint });
    }
    outcome?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    Ok(RunSummary {
        backend: e.backend(),
        n_particles: e.snapshot()?.len(),
        steps: e.step_index() - start,
        wall_seconds: clock.elapsed().as_secs_f64(),
    })
}
