"""The fused tick's compiled DMP step, run on a DMP's online state (for equality tests)."""

from tadmp.core import kernels


def kernel_steps(dmp, n, dt=1e-3):
    """``n`` steps of the compiled DMP step (the fused tick's) from ``dmp``'s online state."""
    from tadmp.core.dmp import BASIS_WINDOW

    st = dmp._state()
    x, v, time = st.x.copy(), st.v.copy(), st.time
    for _ in range(n):
        time = kernels.dmp_step(x, v, st.goal, st.amplitude, time, st.tau * dmp.duration_,
                                dmp.alpha, dmp.beta_, dmp.alpha_s, dmp.centers_, dmp.widths_,
                                dmp.weights_, dt, BASIS_WINDOW)  # fmt: skip
    return x, v
