"""Radio link budget for an isotropic navigation signal (seed 002 Sec 4.1, Eq. 10). dB, m, Hz."""

from __future__ import annotations

import numpy as np

from formulations.core.constants import C_LIGHT


def fspl_db(d, f):
    """Free-space path loss ``20 log10(d) + 20 log10(f) + 20 log10(4 pi / c)``, dB (Eq. 10).

    Args:
        d: distance, m.
        f: carrier frequency, Hz.
    """
    return 20 * np.log10(np.asarray(d, dtype=float)) + 20 * np.log10(f) + 20 * np.log10(4 * np.pi / C_LIGHT)


def max_distance(p_tx_dbw, g_tx_db, g_rx_db, threshold_dbw, margin_db, f):
    """Longest distance at which the received power still meets threshold + margin, m.

    Received power ``P_tx + G_tx + G_rx - FSPL(d)`` must be at least
    ``threshold + margin``; solving Eq. 10 for d.
    """
    allowed = p_tx_dbw + g_tx_db + g_rx_db - threshold_dbw - margin_db
    return 10 ** ((allowed - 20 * np.log10(f) - 20 * np.log10(4 * np.pi / C_LIGHT)) / 20)


def received_power_dbw(p_tx_dbw, g_tx_db, g_rx_db, d, f):
    """Received power, dBW."""
    return p_tx_dbw + g_tx_db + g_rx_db - fspl_db(d, f)


def dbw(p_w):
    """Watts to dBW."""
    return 10 * np.log10(np.asarray(p_w, dtype=float))
