"""A linear spring–damper contact (``law = "linear"``): the simplest smooth law, for tests
and for comparing a model's gait across contact laws. OpenSim has no counterpart, so a model
with it does not export to OpenSim.

For a sphere of radius R, centre c, velocity v, on a body turning at ω (ground frame, x
forward, y up), with the ground's upward normal n and ground point g below c:

    δ        = R − (c − g)·n                     indentation (m)
    v_p      = v + ω × (p − c),  p = c − R n       velocity of the sphere's lowest point
    v_n      = −v_p·n,  v_t = v_p + v_n n         speed into the ground, tangential velocity
    N        = k δ + d v_n s(δ),  s(δ) = ½ (1 + tanh(δ / w))
    F_N      = ½ (N + √(N² + (k w)²))            the spring and damper's push, never a pull
    force on the sphere = F_N n − μ F_N v_t / √(|v_t|² + v_tr²), applied at p

k (``stiffness``) N/m, d (``damping``) N s/m, μ (``friction``), v_tr
(``transition_velocity``) m/s, w (``smoothing``) m: the length over which the damper and
the positive part set in. Out of contact F_N falls off as (k w)² / 4|N|.
"""

from __future__ import annotations

from . import ContactLaw, SphereContact, contact_point


def sphere_contact(center, velocity, omega, radius, constants: dict, ground) -> SphereContact:
    """The law for one sphere (:class:`~biogait.contact.ContactLaw`'s ``sphere``)."""
    import casadi as ca

    k, d = constants["stiffness"], constants["damping"]
    mu, v_tr, w = constants["friction"], constants["transition_velocity"], constants["smoothing"]
    point = contact_point(center, velocity, omega, radius, ground, lambda _: radius)  # lowest
    depth, v_in = point.indentation, point.v_normal
    push = k * depth + d * v_in * 0.5 * (1 + ca.tanh(depth / w))
    normal = 0.5 * (push + ca.sqrt(push**2 + (k * w) ** 2))
    return point.contact(normal, mu * normal, ca.sqrt(point.vtx**2 + point.vty**2 + v_tr**2))


LAW = ContactLaw(
    name="linear",
    constants={
        "stiffness": "N/m",
        "damping": "N s/m",
        "friction": "1",
        "transition_velocity": "m/s",
        "smoothing": "m",
    },
    positive=frozenset({"stiffness", "transition_velocity", "smoothing"}),
    sphere=sphere_contact,
)
