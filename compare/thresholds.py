"""Agreement thresholds between the two discretizations: set from measured errors, in one place.

Read by the tests (and, with the comparison studies, by ``flexarm compare --check``). Each entry is the largest allowed
relative difference of the tip deflections, max |modal - fem| / max |fem| over the run and
over v and w, for the stated discretizations; the comment gives the value measured when it
was set and the margin.
"""

#: modal with 10 modes against the FEM with 32 elements, Newmark, dt = 1e-3 s, straight start.
#: Measured (2026-12-14): case3 paper 1.45e-4, consistent 2.26e-3; case5 paper 2.06e-4,
#: consistent 5.28e-4. Margin x2. The two converge to each other: with 20 modes the same
#: differences are 4.6e-5, 3.8e-4, 2.7e-5, 6.2e-5, so the gap is the modal truncation.
AGREEMENT = {
    ("case3", "paper"): 3e-4,
    ("case3", "consistent"): 4.5e-3,
    ("case5", "paper"): 4e-4,
    ("case5", "consistent"): 1.1e-3,
}
AGREEMENT_RUN = dict(n_modes=10, n_elements=32, dt=1e-3, integrator="newmark")


def relative_difference(a, b):
    """max |a - b| / max |b| over the tip deflections v and w of two Responses on one grid."""
    import numpy as np
    if a.t.shape != b.t.shape or np.max(np.abs(a.t - b.t)) > 1e-12:
        raise ValueError("the two responses are not on the same time grid")
    scale = max(np.max(np.abs(b.tip_v)), np.max(np.abs(b.tip_w)))
    return max(np.max(np.abs(a.tip_v - b.tip_v)), np.max(np.abs(a.tip_w - b.tip_w))) / scale
