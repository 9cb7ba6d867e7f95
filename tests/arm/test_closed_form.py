"""The generated closed-form ROBI kernel: equal to RNEA/CRBA and to the textbook L-E terms."""

from __future__ import annotations

import numpy as np
import pytest

from _helpers import random_box_inertia
from robi.arm import _kernel
from robi.arm.chain import DHChain
from robi.arm.kernels import ChainKernel
from robi.arm.model import closed_form_parameters, robi_dh_table


def random_robi_chain(rng) -> DHChain:
    dh = robi_dh_table(rng.uniform(0.2, 0.5), rng.uniform(0.8, 1.5), rng.uniform(-1.2, 1.2),
                       fork_offset=rng.uniform(-0.1, 0.1))
    mass = rng.uniform(1.0, 80.0, 3)
    com = rng.uniform(-0.8, 0.8, (3, 3))
    inertia = np.array([random_box_inertia(rng, m) for m in mass])
    return DHChain(dh, mass, com, inertia, np.array([-9.81, 0.0, 0.0]))


def test_closed_form_matches_rnea_crba_and_lagrange_euler(rng):
    for _ in range(40):
        chain = random_robi_chain(rng)
        P = closed_form_parameters(chain)
        generic = ChainKernel.from_chain(chain)
        s = np.array(_kernel.SIGN, float)  # the kernel has the model's signs, the chain DH's
        for _ in range(5):
            q, qd, tau = rng.uniform(-3, 3, 3), rng.normal(0, 20, 3), rng.normal(0, 10, 3)
            out2 = np.zeros((2, 6))
            _kernel.robi_forward_dynamics(np.concatenate([s * q, s * qd]), s * tau, P, out2, 1)
            out = s * out2[1, 3:]
            expected = generic.forward_dynamics(q, qd, tau)
            np.testing.assert_allclose(out, expected, rtol=1e-10, atol=1e-10 * np.abs(
                expected).max())
            np.testing.assert_allclose(out, chain.forward_dynamics(q, qd, tau), rtol=1e-9,
                                       atol=1e-9 * np.abs(expected).max())


def random_robi_tree(rng) -> DHChain:
    """A ROBI chain with a fourth link on a randomly placed joint off link 1 (a leaning rider)."""
    from scipy.spatial.transform import Rotation

    chain = random_robi_chain(rng)
    X = np.eye(4)
    X[:3, :3] = Rotation.random(random_state=rng).as_matrix()
    X[:3, 3] = rng.uniform(-1.0, 1.0, 3)
    m4 = rng.uniform(5.0, 60.0)
    return DHChain(np.vstack([chain.dh, np.zeros(4)]), np.append(chain.link_mass, m4),
                   np.vstack([chain.link_com, rng.uniform(-0.5, 0.5, 3)]),
                   np.concatenate([chain.link_inertia, random_box_inertia(rng, m4)[None]]),
                   chain.gravity, parent=[-1, 0, 1, 0],
                   placement=np.concatenate([np.tile(np.eye(4), (3, 1, 1)), X[None]]))


def test_the_leaning_riders_closed_form_matches_rnea_crba_and_lagrange_euler(rng):
    for _ in range(25):
        tree = random_robi_tree(rng)
        P = closed_form_parameters(tree)
        assert P.size == len(_kernel.RIDER_PARAMETERS)
        generic = ChainKernel.from_chain(tree)
        s = np.array(_kernel.RIDER_SIGN, float)
        for _ in range(4):
            q, qd, tau = rng.uniform(-3, 3, 4), rng.normal(0, 20, 4), rng.normal(0, 10, 4)
            out = np.zeros((1, 8))
            _kernel.robi_rider_forward_dynamics(np.concatenate([s * q, s * qd]), s * tau, P,
                                                out, 0)
            got = s * out[0, 4:]
            expected = generic.forward_dynamics(q, qd, tau)
            scale = np.abs(expected).max()
            np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-10 * scale)
            np.testing.assert_allclose(got, tree.forward_dynamics(q, qd, tau), rtol=1e-9,
                                       atol=1e-9 * scale)


def test_model_uses_the_closed_form_kernel(model):
    assert model.kernel.closed_form.size == len(_kernel.PARAMETERS)
    assert model.dynamics.P is model.kernel.closed_form


def test_other_chains_are_refused(rng):
    from _helpers import random_chain

    with pytest.raises(ValueError, match="not a ROBI-structured chain"):
        closed_form_parameters(random_chain(rng, 3))


@pytest.mark.slow
def test_committed_kernel_is_what_the_generator_writes():
    from robi._codegen.arm import OUTPUT, generate_source

    assert OUTPUT.read_text(encoding="utf-8") == generate_source(), (
        "src/robi/arm/_kernel.py is stale: run `python -m robi._codegen`")


def test_tableaux_are_scipys():
    from robi._codegen.tableaux import scipy_tableaux
    from robi.integrate import rk

    for name, data in scipy_tableaux().items():
        tab = rk.TABLEAUX[name]
        for key, value in data.items():
            np.testing.assert_array_equal(getattr(tab, key), value, err_msg=f"{name}.{key}")
