//! The CPU reference path: one file per GPU kernel, same name, same buffers, same loop shape,
//! computed in f64 and parallel per element with rayon (results do not depend on the threads).

pub mod bin_cells;
pub mod forces;
pub mod integrate;
pub mod neighbors;
pub mod prefix_sum;
pub mod reduce;
pub mod walls;

use crate::math::Dim;
use crate::model::Model;
use crate::neighbor::Grid;
use crate::state::Particles;
use forces::ContactForces;
use neighbors::ContactList;
pub use reduce::Observation;

/// A contact as seen from outside: members by id (`second` is a wall index when `wall`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    pub first: u32,
    pub second: u32,
    pub wall: bool,
    /// f_n, N.
    pub normal_force: f64,
    /// ξ_n, m.
    pub overlap: f64,
}

/// The smooth-DEM step on the CPU: state plus the neighbour lists and the last contact forces.
pub struct CpuEngine<D: Dim> {
    pub model: Model<D>,
    pub particles: Particles<D>,
    /// Index of the step whose forces are computed next.
    pub step: u64,
    /// Neighbour-list rebuilds so far.
    pub rebuilds: u64,
    grid: Grid<D>,
    pairs: ContactList<D>,
    incoming_start: Vec<u32>,
    incoming: Vec<u32>,
    walls: ContactList<D>,
    pair_out: ContactForces<D>,
    wall_out: ContactForces<D>,
    position_at_build: Vec<D::Vector>,
    time_at_build: f64,
    built: bool,
}

impl<D: Dim> CpuEngine<D> {
    /// An engine at step `step` with the given particles and tangential springs (`pairs`, `walls`
    /// may be compact lists, e.g. from a checkpoint).
    pub fn with_history(
        model: Model<D>,
        particles: Particles<D>,
        step: u64,
        pairs: ContactList<D>,
        walls: ContactList<D>,
    ) -> Self {
        let n = particles.len();
        let r_max = particles.radius.iter().cloned().fold(0.0, f64::max);
        let grid = Grid::new(&model.domain, 2.0 * r_max + model.skin, n);
        Self {
            model,
            particles,
            step,
            rebuilds: 0,
            grid,
            pairs,
            incoming_start: vec![0; n + 1],
            incoming: vec![],
            walls,
            pair_out: ContactForces::default(),
            wall_out: ContactForces::default(),
            position_at_build: vec![],
            time_at_build: 0.0,
            built: false,
        }
    }

    pub fn new(model: Model<D>, particles: Particles<D>) -> Self {
        let n = particles.len();
        Self::with_history(model, particles, 0, ContactList::empty(n), ContactList::empty(n))
    }

    pub fn time(&self) -> f64 {
        self.model.time(self.step)
    }

    /// Rebuilds the lists when a particle may have moved, relative to a partner, past the skin.
    fn update_lists(&mut self) {
        let t = self.time();
        if self.built {
            let moved = neighbors::max_displacement(
                &self.model.domain,
                &self.particles.position,
                &self.position_at_build,
            );
            let wall_moved = self
                .model
                .walls
                .iter()
                .map(|w| D::dot(w.velocity, w.normal).abs() * (t - self.time_at_build))
                .fold(0.0, f64::max);
            if moved + wall_moved <= 0.5 * self.model.skin {
                return;
            }
        }
        let (m, p) = (&self.model, &self.particles);
        let cells = bin_cells::bin_cells(&self.grid, &p.position);
        self.pairs = neighbors::neighbors(
            &self.grid, &cells, &m.domain, &p.position, &p.radius, m.skin, &self.pairs, m.friction,
        );
        (self.incoming_start, self.incoming) = neighbors::incoming_index(&self.pairs, p.len());
        self.walls =
            neighbors::wall_neighbors(&m.walls, &p.position, &p.radius, m.skin, t, &self.walls, m.friction);
        self.position_at_build = p.position.clone();
        self.time_at_build = t;
        self.built = true;
        self.rebuilds += 1;
    }

    /// Contact forces at the current step: lists, pair and wall forces, gather.
    pub fn compute_forces(&mut self) {
        self.update_lists();
        let t = self.time();
        let m = &self.model;
        self.pair_out =
            forces::pair_forces(&self.particles, &m.domain, &m.pairs, m.friction, m.dt, &mut self.pairs);
        self.wall_out =
            walls::wall_forces(&self.particles, &m.walls, &m.pairs, m.friction, m.dt, t, &mut self.walls);
        forces::gather(
            &mut self.particles,
            &self.pairs,
            &self.incoming_start,
            &self.incoming,
            &self.pair_out,
            &self.walls,
            &self.wall_out,
        );
    }

    /// Advances positions and velocities by one step with the forces of [`Self::compute_forces`].
    pub fn integrate(&mut self) {
        let m = &self.model;
        integrate::integrate(
            &mut self.particles,
            &m.domain,
            m.gravity,
            m.dt,
            m.velocity_lag(self.step),
            m.friction,
        );
        self.step += 1;
    }

    /// One full step.
    pub fn step(&mut self) {
        self.compute_forces();
        self.integrate();
    }

    /// The series quantities at the current step (after [`Self::compute_forces`]).
    pub fn observe(&self) -> Observation<D> {
        let m = &self.model;
        let wall_material: Vec<u32> = m.walls.iter().map(|w| w.material).collect();
        reduce::reduce(
            &self.particles,
            m.gravity,
            m.velocity_lag(self.step),
            &self.pairs,
            &self.pair_out,
            &self.walls,
            &self.wall_out,
            &wall_material,
            &m.pairs,
            self.step,
            self.time(),
        )
    }

    /// U(t) and ω(t) of every particle (after [`Self::compute_forces`]).
    pub fn velocities_at_step(&self) -> (Vec<D::Vector>, Vec<D::AngVector>) {
        let lag = self.model.velocity_lag(self.step);
        let n = self.particles.len();
        let v = (0..n).map(|i| reduce::velocity_at(&self.particles, self.model.gravity, lag, i)).collect();
        let w = (0..n).map(|i| reduce::angular_velocity_at(&self.particles, lag, i)).collect();
        (v, w)
    }

    /// Touching contacts of the last force evaluation.
    pub fn contacts(&self) -> Vec<Contact> {
        let id = &self.particles.id;
        let mut out = Vec::new();
        for (list, res, wall) in [(&self.pairs, &self.pair_out, false), (&self.walls, &self.wall_out, true)] {
            for (k, &[i, j]) in list.pairs.iter().enumerate() {
                if res.overlap[k] > 0.0 {
                    out.push(Contact {
                        first: id[i as usize],
                        second: if wall { j } else { id[j as usize] },
                        wall,
                        normal_force: res.normal_force[k],
                        overlap: res.overlap[k],
                    });
                }
            }
        }
        out
    }

    /// Contacts in the neighbour lists (touching or within the skin).
    pub fn listed_contacts(&self) -> usize {
        self.pairs.pairs.len() + self.walls.pairs.len()
    }

    /// The tangential springs worth keeping, for a checkpoint: (particle pairs, wall contacts).
    pub fn history(&self) -> (ContactList<D>, ContactList<D>) {
        let n = self.particles.len();
        (self.pairs.compact(n), self.walls.compact(n))
    }
}
