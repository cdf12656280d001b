//! Structure-of-arrays body storage.

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Kinematic constraint of one body.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub enum Constraint {
    /// Free 6-DOF body.
    #[default]
    Free,
    /// Translates only along the given unit axis and never rotates (the paper's boulders).
    Axis(DVec3),
    /// Never moves nor rotates (infinite-mass obstacle made of a body).
    Fixed,
    /// Translates freely but never rotates.
    NoRotation,
}

impl Constraint {
    /// Whether rotation is locked.
    pub fn locks_rotation(&self) -> bool {
        !matches!(self, Constraint::Free)
    }
}

/// Spheres as a structure of arrays; index = body id in this storage.
///
/// Positions are never wrapped into a periodic box: self-gravity needs the real positions.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Bodies {
    /// Centre positions \[m\].
    pub pos: Vec<DVec3>,
    /// Velocities \[m/s\].
    pub vel: Vec<DVec3>,
    /// Angular velocities \[rad/s\].
    pub omega: Vec<DVec3>,
    /// Total force of the current step \[N\].
    pub force: Vec<DVec3>,
    /// Total torque of the current step \[N m\].
    pub torque: Vec<DVec3>,
    /// Radii \[m\].
    pub radius: Vec<f64>,
    /// Masses \[kg\].
    pub mass: Vec<f64>,
    /// 1/mass, 0 for fixed bodies \[1/kg\].
    pub inv_mass: Vec<f64>,
    /// 1/I with I = 2/5 m r² (solid sphere), 0 if rotation is locked \[1/(kg m²)\].
    pub inv_inertia: Vec<f64>,
    /// Group id (used by the gravity interaction matrix and outputs).
    pub group: Vec<u32>,
    /// Material id (index into the scene's materials).
    pub material: Vec<u32>,
    /// Kinematic constraint.
    pub constraint: Vec<Constraint>,
}

impl Bodies {
    /// Empty storage.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of bodies.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True if no bodies.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Append a solid sphere of given density; returns its index.
    #[allow(clippy::too_many_arguments)]
    pub fn push_sphere(
        &mut self,
        pos: DVec3,
        vel: DVec3,
        radius_m: f64,
        density_kg_m3: f64,
        group: u32,
        material: u32,
        constraint: Constraint,
    ) -> usize {
        let mass = density_kg_m3 * 4.0 / 3.0 * std::f64::consts::PI * radius_m.powi(3);
        self.push_with_mass(pos, vel, radius_m, mass, group, material, constraint)
    }

    /// Append a sphere of explicit mass; returns its index.
    #[allow(clippy::too_many_arguments)]
    pub fn push_with_mass(
        &mut self,
        pos: DVec3,
        vel: DVec3,
        radius_m: f64,
        mass_kg: f64,
        group: u32,
        material: u32,
        constraint: Constraint,
    ) -> usize {
        self.pos.push(pos);
        self.vel.push(vel);
        self.omega.push(DVec3::ZERO);
        self.force.push(DVec3::ZERO);
        self.torque.push(DVec3::ZERO);
        self.radius.push(radius_m);
        self.mass.push(mass_kg);
        self.group.push(group);
        self.material.push(material);
        self.constraint.push(constraint);
        self.inv_mass.push(0.0);
        self.inv_inertia.push(0.0);
        let i = self.len() - 1;
        self.set_constraint(i, constraint);
        i
    }

    /// Change the constraint of body `i`, updating the inverse mass/inertia and velocities.
    pub fn set_constraint(&mut self, i: usize, c: Constraint) {
        self.constraint[i] = c;
        let m = self.mass[i];
        let inertia = 0.4 * m * self.radius[i] * self.radius[i];
        self.inv_mass[i] = if matches!(c, Constraint::Fixed) {
            0.0
        } else {
            1.0 / m
        };
        self.inv_inertia[i] = if c.locks_rotation() {
            0.0
        } else {
            1.0 / inertia
        };
        if c.locks_rotation() {
            self.omega[i] = DVec3::ZERO;
        }
        match c {
            Constraint::Fixed => self.vel[i] = DVec3::ZERO,
            Constraint::Axis(a) => self.vel[i] = a * self.vel[i].dot(a),
            _ => {}
        }
    }

    /// Moment of inertia of body i (solid sphere).
    pub fn inertia(&self, i: usize) -> f64 {
        0.4 * self.mass[i] * self.radius[i] * self.radius[i]
    }

    /// Translational + rotational kinetic energy \[J\], summed in index order (deterministic).
    pub fn kinetic_energy(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..self.len() {
            e += 0.5 * self.mass[i] * self.vel[i].length_squared()
                + 0.5 * self.inertia(i) * self.omega[i].length_squared();
        }
        e
    }

    /// Total mass and centre of mass.
    pub fn centre_of_mass(&self) -> (f64, DVec3) {
        let mut m = 0.0;
        let mut c = DVec3::ZERO;
        for i in 0..self.len() {
            m += self.mass[i];
            c += self.mass[i] * self.pos[i];
        }
        (m, if m > 0.0 { c / m } else { DVec3::ZERO })
    }
}

/// The bodies' kinematic state as a prepared scene stores it: what a later stage needs to start
/// again from the same bodies, in body order. One type for every stored state (a settled bridge,
/// a prepared pond, a formed aggregate), each of which flattens it into its own record, so the
/// stored JSON keeps the keys `pos`, `vel`, `omega`, `radius` at that place. Masses, groups and
/// constraints are the scene's to restore: they follow from its layout, not from the run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct BodyKinematics {
    /// Centre positions \[m\].
    pub pos: Vec<DVec3>,
    /// Velocities \[m/s\].
    pub vel: Vec<DVec3>,
    /// Angular velocities \[rad/s\].
    pub omega: Vec<DVec3>,
    /// Radii \[m\].
    pub radius: Vec<f64>,
}

impl BodyKinematics {
    /// The kinematic state of `bodies` now.
    pub fn of(bodies: &Bodies) -> Self {
        BodyKinematics {
            pos: bodies.pos.clone(),
            vel: bodies.vel.clone(),
            omega: bodies.omega.clone(),
            radius: bodies.radius.clone(),
        }
    }

    /// Number of bodies.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True if no bodies.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Checks that every array has one entry per body and every value is finite, naming the
    /// first that is not (a stored state is input: it is checked before a run starts from it).
    pub fn validate(&self) -> crate::Result<()> {
        use crate::error::invalid;
        let n = self.pos.len();
        let per_body = format!("{n} entries, one per position");
        for (name, len) in [
            ("stored bodies: vel", self.vel.len()),
            ("stored bodies: omega", self.omega.len()),
            ("stored bodies: radius", self.radius.len()),
        ] {
            if len != n {
                return Err(invalid(name, format!("{len} entries"), &per_body));
            }
        }
        let vectors = [
            ("stored bodies: pos", &self.pos),
            ("stored bodies: vel", &self.vel),
            ("stored bodies: omega", &self.omega),
        ];
        for (name, v) in vectors {
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                let value = format!("{} at body {i}", v[i]);
                return Err(invalid(name, value, "finite components"));
            }
        }
        if let Some(i) = self
            .radius
            .iter()
            .position(|&r| !(r > 0.0 && r.is_finite()))
        {
            let value = format!("{} at body {i}", self.radius[i]);
            return Err(invalid("stored bodies: radius", value, "> 0 and finite"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two() -> Bodies {
        let mut b = Bodies::new();
        b.push_sphere(DVec3::ZERO, DVec3::X, 0.5, 1000.0, 0, 0, Constraint::Free);
        b.push_sphere(DVec3::Z, DVec3::ZERO, 0.25, 1000.0, 0, 0, Constraint::Fixed);
        b
    }

    #[test]
    fn stored_bodies_are_what_the_bodies_hold_and_are_checked_before_use() {
        let b = two();
        let k = BodyKinematics::of(&b);
        assert_eq!(
            (k.pos.clone(), k.vel.clone()),
            (b.pos.clone(), b.vel.clone())
        );
        assert_eq!(
            (k.omega.clone(), k.radius.clone()),
            (b.omega.clone(), b.radius.clone())
        );
        k.validate().unwrap();

        let mut short = k.clone();
        short.vel.pop();
        let e = short.validate().unwrap_err().to_string();
        assert!(e.contains("vel") && e.contains("1 entries"), "{e}");

        let mut nan = k.clone();
        nan.omega[1].y = f64::NAN;
        let e = nan.validate().unwrap_err().to_string();
        assert!(e.contains("omega") && e.contains("body 1"), "{e}");

        let mut flat = k;
        flat.radius[0] = 0.0;
        let e = flat.validate().unwrap_err().to_string();
        assert!(e.contains("radius") && e.contains("body 0"), "{e}");
    }
}
