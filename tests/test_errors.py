"""The shared helpers of :mod:`emdp_drive.errors` and the baselines' one ``predict``."""

from __future__ import annotations

import math

import numpy as np
import pytest

from emdp_drive.baselines._policy import Predictor
from emdp_drive.errors import ConfigError, check_positive, import_extra


def test_check_positive_names_the_first_bad_value_in_keyword_order():
    check_positive("Thing", a=1, b=0.5, c=np.float32(2.0))
    with pytest.raises(ConfigError, match=r"^Thing: 'b' must be > 0, got 0$"):
        check_positive("Thing", a=1.0, b=0, c=-1.0)
    # NumPy scalars show as plain values, like every EmdpError message
    with pytest.raises(ConfigError, match=r"^Thing: 'a' must be > 0, got -1.5$"):
        check_positive("Thing", a=np.float64(-1.5))
    for bad in (math.inf, math.nan):
        with pytest.raises(ConfigError, match="'a' must be > 0"):
            check_positive("Thing", a=bad)


def test_import_extra_imports_or_names_the_extra():
    assert import_extra("math", "unused") is math
    with pytest.raises(ConfigError, match=r"^needs it: pip install 'x\[y\]'$") as info:
        import_extra("emdp_drive_no_such_module", "needs it: pip install 'x[y]'")
    assert isinstance(info.value.__cause__, ImportError)


def test_predictor_is_sb3_predict_over_act():
    class Doubler(Predictor):
        def _act(self, observation, deterministic):
            return np.asarray(observation) * (2 if deterministic else 3)

    action, state = Doubler().predict(np.ones(2))
    assert state is None and action.tolist() == [2.0, 2.0]
    action, _ = Doubler().predict(np.ones(2), None, None, False)
    assert action.tolist() == [3.0, 3.0]
    with pytest.raises(NotImplementedError, match="Predictor does not implement _act"):
        Predictor().predict(np.ones(2))
