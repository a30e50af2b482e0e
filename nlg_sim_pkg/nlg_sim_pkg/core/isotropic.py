"""Coherence of two parallel wheel tracks on an isotropic surface (the second track of a runway).

An isotropic surface has a radially symmetric 2-D spectrum S2(kappa). A straight track sees its
line projection, the 1-D PSD G(n) = 2 int_n^inf S2(k) k / sqrt(k^2 - n^2) dk, and two tracks b
apart have the cross-spectrum G_b(n) = 2 int_n^inf S2(k) k cos(2 pi b sqrt(k^2 - n^2)) /
sqrt(k^2 - n^2) dk (Kamash and Robson, J. Sound Vib. 57(1), 1978, the standard derivation; also
Dodds and Robson 1973). For the Lorentzian line PSD of the paper's Eq. 1, G ~ 1/(n^2 + nu^2),
the 2-D spectrum is S2 ~ (k^2 + nu^2)^(-3/2) (the 2-D transform of exp(-2 pi nu r)), and with
u = sqrt(k^2 - n^2), a = sqrt(n^2 + nu^2), beta = 2 pi b:

    G(n)   = 2c int_0^inf du / (u^2 + a^2)^(3/2)              = 2c / a^2
    G_b(n) = 2c int_0^inf cos(beta u) / (u^2 + a^2)^(3/2) du  = 2c beta K1(beta a) / a

so the coherence is real (no phase lag between the tracks) and

    gamma(n) = G_b(n) / G(n) = beta a K1(beta a),   a = sqrt(n^2 + nu^2)          (K1: Bessel)

nu = 0 gives the n^-2 law of ISO 8608 (w = 2) and Houbolt. gamma -> 1 for long waves and decays
for wavelengths shorter than about 2 pi b. The cut-off w_o (and ISO 8608's lower band edge) is
read as a filter applied alike to both tracks (the tyre envelope), so it leaves gamma unchanged
inside the band. Check (tests/unit/test_runway_classes.py): int_0^inf G gamma dn equals the
along-track autocorrelation at lag b, (pi eta / 2 nu) exp(-2 pi nu b), as isotropy requires.
"""

from __future__ import annotations

import numpy as np


def bessel_coherence(spatial_frequency: np.ndarray, separation: float, correlation: float = 0.0) -> np.ndarray:
    """gamma(n) = beta a K1(beta a) with beta = 2 pi separation, a = sqrt(n^2 + correlation^2).

    spatial_frequency n [cycle/m], separation b [m] (S_y), correlation nu [cycle/m]; gamma(0) = 1
    for nu = 0 (the limit x K1(x) -> 1)."""
    from scipy.special import k1  # only here: the live runway node never needs it with independent tracks

    if not (np.isfinite(separation) and separation > 0):
        raise ValueError(f"track separation [m] must be finite and > 0, got {separation!r}")
    argument = 2 * np.pi * separation * np.sqrt(np.asarray(spatial_frequency, dtype=float) ** 2 + correlation**2)
    with np.errstate(invalid="ignore", over="ignore"):
        value = argument * k1(np.where(argument > 0, argument, 1.0))
    return np.where(argument > 0, value, 1.0)


def combine_tracks(coherence: np.ndarray, shared_phase: np.ndarray, own_phase: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gain and phase of the second track's components: gamma e^{i phi} + sqrt(1 - gamma^2) e^{i psi}.

    Each component of the second track is the coherent part gamma A cos(k x + phi) of the first
    track's component plus an independent part sqrt(1 - gamma^2) A cos(k x + psi), psi uniform:
    its expected power is A^2 / 2 (the same PSD) and its expected cross-power with the first
    track is gamma A^2 / 2 (the coherence). Written as one cosine: amplitude gain |c|, phase arg c.
    """
    gamma = np.clip(coherence, 0.0, 1.0)
    phasor = gamma * np.exp(1j * shared_phase) + np.sqrt(1.0 - gamma**2) * np.exp(1j * own_phase)
    return np.abs(phasor), np.angle(phasor)
