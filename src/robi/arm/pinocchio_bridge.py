"""Export a DH chain to Pinocchio (PyPI ``pin``), for cross-checks and for robotics users.

Pinocchio is an optional dependency (installed with the ``test`` extra); it is imported only
when :func:`to_pinocchio` is called.
"""

from __future__ import annotations

from robi.arm.chain import DHChain, dh_transform

__all__ = ["to_pinocchio"]


def to_pinocchio(chain: DHChain):
    """Return the same chain as a ``pinocchio.Model``.

    Joint i is a revolute-z joint in DH frame i−1.

    Link inertias are moved from DH frame i into the joint frame with the constant part of the
    DH transform, Rz(θ_i)·Tz(d_i)·Tx(a_i)·Rx(α_i); gravity is copied.

    >>> from robi import load, RobiModel
    >>> to_pinocchio(RobiModel(load("thesis-2006")).reference).nq
    3
    """
    import pinocchio as pin

    model = pin.Model()
    model.gravity.linear = chain.gravity
    parent, placement = 0, pin.SE3.Identity()
    for i in range(chain.n):
        jid = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i + 1}")
        B = dh_transform(0.0, *chain.dh[i])  # joint frame -> DH frame i
        Rb, pb = B[:3, :3], B[:3, 3]
        inertia = pin.Inertia(chain.link_mass[i], Rb @ chain.link_com[i] + pb,
                              Rb @ chain.link_inertia[i] @ Rb.T)
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        parent, placement = jid, pin.SE3(Rb, pb)
    return model
