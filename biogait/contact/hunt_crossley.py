"""Smooth Hunt–Crossley contact (``law = "hunt_crossley"``, the shipped model's): a sphere
against the ground.

The law is that of OpenSim's SmoothSphereHalfSpaceForce (Serrancolí et al. 2019, as
implemented in Simbody), for a sphere of radius R whose centre is at c with velocity v and
whose body turns at ω (planar, ground frame, x forward, y up):

    n        unit normal of the ground at the sphere, pointing up (out of the ground)
    δ        = R − (c − g)·n                      indentation (m), g the ground point below c
    p        = c − (R − δ/2) n                    contact point, midway into the overlap
    v_p      = v + ω × (p − c)                    velocity of the sphere at p
    v_n      = −v_p·n,  v_t = v_p + v_n n          speed into the ground, tangential velocity
    k        = E^(2/3) / 2
    F_H      = 4/3 k √(R k) (δ² + cf)^(3/4) (1/2 + 1/2 tanh(b_d δ))           Hertz
    F_N      = F_H (1 + 3/2 c v_n) (1/2 + 1/2 tanh(b_v (v_n + 2/(3 c))))        Hunt–Crossley
    s        = √(|v_t|² + cf),  r = s / v_tr
    F_f      = F_N (min_δ(r, 1) (μ_d + 2 (μ_s − μ_d)/(1 + r²)) + μ_v s)          friction
    force on the sphere = F_N n − F_f v_t / s, applied at p

Units: E (``stiffness``) N/m², c (``dissipation``) s/m, b_d 1/m, b_v s/m, cf N, v_tr m/s.

**The one deviation from OpenSim.** OpenSim's friction has min(r, 1), whose slope jumps at
slip speed = transition velocity: the one kink of the law. It stopped Newton-type solvers
(the collocation's Ipopt did not converge with it) and made every contact onset a jump in
an integrator's error. Here min_δ(r, 1) = r − relu_δ(r − 1) with

    relu_δ(u) = ½ (u + √(u² + δ² b(u/δ))),   b(x) = exp(1 − 1/(1 − x²)) for |x| < 1, else 0

(δ = :data:`FRICTION_SMOOTHING`): b is a C∞ bump, so the law is C∞ everywhere, and it is
exactly OpenSim's wherever |r − 1| ≥ δ. Inside that window min_δ is increasing and lies
below min(r, 1) by at most δ/2, at r = 1: the friction force is at most μ_d δ/2 of the
normal force lower there (2 % of it with the model's μ_d = 0.8), at slip speeds within
δ v_tr of the transition velocity.
"""

from __future__ import annotations

from . import ContactLaw, SphereContact, contact_point

# δ of the friction's smooth minimum, in units of the slip ratio r = slip / v_tr: the law is
# OpenSim's exactly where |r − 1| ≥ δ (module docstring)
FRICTION_SMOOTHING = 0.05


def smooth_min_one(r, width: float = FRICTION_SMOOTHING):
    """min(r, 1), made C∞ within ``width`` of r = 1 and exact outside (module docstring);
    numbers, SX and MX alike."""
    import casadi as ca

    u = r - 1
    x2 = (u / width) ** 2
    # the bump; its argument floored where exp underflows to 0 anyway (1/w > 709), so that
    # no derivative divides by zero outside the window
    bump = ca.exp(1 - 1 / ca.fmax(1 - x2, 1e-3))
    return r - 0.5 * (u + ca.sqrt(u**2 + width**2 * bump))


def sphere_contact(center, velocity, omega, radius, constants: dict, ground) -> SphereContact:
    """The law for one sphere (:class:`~biogait.contact.ContactLaw`'s ``sphere``)."""
    import casadi as ca

    E = constants["stiffness"]
    c = constants["dissipation"]
    mu_s, mu_d = constants["static_friction"], constants["dynamic_friction"]
    mu_v = constants["viscous_friction"]
    v_tr = constants["transition_velocity"]
    cf = constants["constant_contact_force"]
    b_d, b_v = constants["hertz_smoothing"], constants["hunt_crossley_smoothing"]

    # the contact point midway into the overlap, R − δ/2 from the centre
    point = contact_point(center, velocity, omega, radius, ground, lambda d: radius - d / 2)
    indentation, v_normal = point.indentation, point.v_normal
    k = 0.5 * E ** (2.0 / 3.0)
    hertz = (
        (4.0 / 3.0)
        * k
        * ca.sqrt(radius * k)
        * (indentation**2 + cf) ** 0.75
        * (0.5 + 0.5 * ca.tanh(b_d * indentation))
    )
    normal = (
        hertz * (1 + 1.5 * c * v_normal) * (0.5 + 0.5 * ca.tanh(b_v * (v_normal + 2.0 / (3.0 * c))))
    )
    slip = ca.sqrt(point.vtx**2 + point.vty**2 + cf)
    ratio = slip / v_tr
    friction = normal * (
        smooth_min_one(ratio) * (mu_d + 2 * (mu_s - mu_d) / (1 + ratio**2)) + mu_v * slip
    )
    return point.contact(normal, friction, slip)


LAW = ContactLaw(
    name="hunt_crossley",
    constants={
        "stiffness": "N/m^2",
        "dissipation": "s/m",
        "static_friction": "1",
        "dynamic_friction": "1",
        "viscous_friction": "s/m",
        "transition_velocity": "m/s",
        "constant_contact_force": "N",
        "hertz_smoothing": "1/m",
        "hunt_crossley_smoothing": "s/m",
    },
    positive=frozenset(
        {
            "stiffness",
            "dissipation",
            "transition_velocity",
            "hertz_smoothing",
            "hunt_crossley_smoothing",
            "constant_contact_force",
        }
    ),
    sphere=sphere_contact,
    opensim_force="SmoothSphereHalfSpaceForce",
)
