//! The contact network of a force evaluation as measurements and output read it, whichever
//! backend computed it.

use crate::math::Dim;
use crate::neighbor::list::NeighborList;
use crate::state::Particles;

/// A contact as seen from outside: members by id (`second` is a wall index when `wall`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    pub first: u32,
    pub second: u32,
    pub wall: bool,
    /// f_n, N.
    pub normal_force: f64,
}

/// The contact network of the last force evaluation, as the measurements read it.
#[derive(Clone, Debug)]
pub struct ContactState<D: Dim> {
    pub list: NeighborList<D>,
    /// Per list slot: the force on the row's particle (zero when not touching).
    pub slot_force: Vec<D::Vector>,
    /// Per wall slot (i · n_walls + w): the force on the particle.
    pub wall_force: Vec<D::Vector>,
}

impl<D: Dim> ContactState<D> {
    /// The touching particle pairs, each once (i < j): (i, j, ℓ = x_j − x_i by minimum image,
    /// force on i).
    pub fn touching_pairs<'a>(
        &'a self,
        p: &'a Particles<D>,
        domain: &'a crate::boundary::Domain<D>,
    ) -> impl Iterator<Item = (usize, usize, D::Vector, D::Vector)> + 'a {
        (0..p.len()).flat_map(move |i| {
            self.list.row(i).filter_map(move |k| {
                let j = self.list.partner[k] as usize;
                let f = self.slot_force[k];
                (j > i && f != D::zero()).then(|| (i, j, domain.minimum_image(p.position[j] - p.position[i]), f))
            })
        })
    }
}

/// Touching contacts from a list's f_n per slot (each pair once) and the wall slots' f_n.
pub fn contacts<D: Dim>(
    id: &[u32],
    list: &NeighborList<D>,
    normal_force: &[f64],
    wall_normal_force: &[f64],
    n_walls: usize,
) -> Vec<Contact> {
    let mut out = Vec::new();
    for i in 0..id.len() {
        for k in list.row(i) {
            let j = list.partner[k] as usize;
            if j > i && normal_force[k] > 0.0 {
                out.push(Contact { first: id[i], second: id[j], wall: false, normal_force: normal_force[k] });
            }
        }
    }
    for (k, &f) in wall_normal_force.iter().enumerate() {
        if f > 0.0 {
            out.push(Contact { first: id[k / n_walls], second: (k % n_walls) as u32, wall: true, normal_force: f });
        }
    }
    out
}

/// One touching contact of a force evaluation as output reads it: the members by id (`second` is
/// a wall index when `wall`), the branch vector ℓ from the first grain's centre to the second's
/// (to the contact point on a wall), the force on the first grain, and f_n = −f·n with n = ℓ/|ℓ|
/// (positive in compression); the tangential force is f + f_n n.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Record<D: Dim> {
    pub first: u32,
    pub second: u32,
    pub wall: bool,
    pub branch: D::Vector,
    pub force: D::Vector,
    pub normal_force: f64,
}

impl<D: Dim> Record<D> {
    /// The force's part in the tangent plane, N.
    pub fn tangential_force(&self) -> D::Vector {
        let n = self.branch * (1.0 / D::norm(self.branch));
        self.force + n * self.normal_force
    }
}

/// Every touching contact of `c` (pairs once, i < j, by ids, then wall contacts by particle and
/// wall, whatever order the list holds them in), for particles `p` at
/// the positions of the evaluation at time `time` (s): a pair that overlaps or carries a force
/// (contact dynamics' contacts may carry one at a gap), a particle within its radius of a wall or
/// pushed by it. Touching pairs whose force the law clamps to zero are kept, so the count is the
/// series' `n_contacts`.
pub fn records<D: Dim>(p: &Particles<D>, domain: &crate::boundary::Domain<D>, walls: &[crate::boundary::Wall<D>], time: f64, c: &ContactState<D>) -> Vec<Record<D>> {
    let mut out = Vec::new();
    for i in 0..p.len() {
        for k in c.list.row(i) {
            let j = c.list.partner[k] as usize;
            if j <= i {
                continue;
            }
            let branch = domain.minimum_image(p.position[j] - p.position[i]);
            // + 0 turns −0 into 0: a zero force's sign depends on whether the step evaluated the
            // slot or kept its zeros, which a resumed run's list may decide otherwise.
            let (dist, force) = (D::norm(branch), c.slot_force[k] + D::zero());
            if (dist < p.radius[i] + p.radius[j] || force != D::zero()) && dist > 0.0 {
                let normal_force = -D::dot(force, branch) / dist + 0.0;
                out.push(Record { first: p.id[i], second: p.id[j], wall: false, branch, force, normal_force });
            }
        }
    }
    for (k, &force) in c.wall_force.iter().enumerate() {
        let (i, w, force) = (k / walls.len(), k % walls.len(), force + D::zero());
        let wall = &walls[w];
        let h = wall.distance(p.position[i], time);
        if (h < p.radius[i] || force != D::zero()) && h > 0.0 {
            let branch = wall.normal * -h;
            out.push(Record { first: p.id[i], second: w as u32, wall: true, branch, force, normal_force: D::dot(force, wall.normal) + 0.0 });
        }
    }
    out.sort_by_key(|r| (r.wall, r.first, r.second));
    out
}
