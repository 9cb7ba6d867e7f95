"""Export a DH chain to Pinocchio (PyPI ``pin``), for cross-checks and for robotics users.

Pinocchio is an optional dependency (installed with the ``test`` extra); it is imported only
when :func:`to_pinocchio` is called.
"""

from __future__ import annotations

import numpy as np

from robi.arm.chain import DHChain, dh_transform

__all__ = ["to_pinocchio"]


def to_pinocchio(chain: DHChain):
    """Return the same chain or tree as a ``pinocchio.Model``.

    Joint i is a revolute-z joint on its parent's joint (Pinocchio's 0, the universe, for the
    base), placed by the constant part of the parent's DH transform, Rz(θ_p)·Tz(d_p)·Tx(a_p)·
    Rx(α_p), followed by joint i's own placement X_i. Link inertias are moved from DH frame i
    into the joint frame with the constant part of its own DH transform; gravity is copied.

    >>> from robi import load, RobiModel
    >>> to_pinocchio(RobiModel(load("thesis-2006")).reference).nq
    3
    """
    import pinocchio as pin

    model = pin.Model()
    model.gravity.linear = chain.gravity
    ids = []  # Pinocchio's joint id of each of ours
    for i in range(chain.n):
        k = int(chain.parent[i])
        # parent's joint frame -> parent's DH frame -> this joint's frame
        X = (np.eye(4) if k < 0 else dh_transform(0.0, *chain.dh[k])) @ chain.placement[i]
        jid = model.addJoint(0 if k < 0 else ids[k], pin.JointModelRZ(),
                             pin.SE3(X[:3, :3], X[:3, 3]), f"joint{i + 1}")
        ids.append(jid)
        B = dh_transform(0.0, *chain.dh[i])  # joint frame -> DH frame i
        Rb, pb = B[:3, :3], B[:3, 3]
        inertia = pin.Inertia(chain.link_mass[i], Rb @ chain.link_com[i] + pb,
                              Rb @ chain.link_inertia[i] @ Rb.T)
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
    return model
