"""The predicted-vs-simulated figure is drawn and written."""

import numpy as np
import pytest

from calibration.plots import predicted_vs_simulated, save_figure
from calibration.surrogate import metrics


def test_predicted_vs_simulated_png(tmp_path):
    rng = np.random.default_rng(0)
    Y = rng.random((10, 5))
    P = Y + 0.01 * rng.standard_normal(Y.shape)
    fig = predicted_vs_simulated(Y, P, std=np.full(Y.shape, 0.01), metrics=metrics(Y, P), units="Pa")
    ax = fig.axes[0]
    assert ax.get_xlabel() == "simulated [Pa]"
    assert "R2 = " in ax.texts[0].get_text()
    path = save_figure(fig, tmp_path / "loo.png")
    assert path.read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(ValueError, match="shapes"):
        predicted_vs_simulated(Y, P[:5])
