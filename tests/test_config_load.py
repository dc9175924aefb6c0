"""The config loaders share mares_logs.config.load: shipped default, source recorded, overrides,
and one error line that starts with the file's path."""

from __future__ import annotations

import pytest

from mares_logs.analysis.config import load_diagnose_config
from mares_logs.analysis.replay import load_replay_config
from mares_logs.control.degraded_config import load_degraded_config
from mares_logs.control.normal import load_gains
from mares_logs.errors import ConfigError
from mares_logs.estimation import load_analysis_config
from mares_logs.report.settings import load_report_settings

LOADERS = (load_analysis_config, load_replay_config, load_diagnose_config, load_degraded_config, load_gains,
           load_report_settings)


@pytest.mark.parametrize("loader", LOADERS)
def test_default_loads_and_unknown_key_names_the_file(loader, tmp_path):
    cfg = loader()
    if hasattr(cfg, "source"):
        assert str(cfg.source).endswith(".toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("no_such_key_anywhere = 1\n")
    with pytest.raises(ConfigError) as exc:
        loader(bad)
    assert str(exc.value).startswith(str(bad)) and "\n" not in str(exc.value)


def test_overrides_still_apply():
    base = load_degraded_config()
    changed = load_degraded_config(overrides={"k_sigma_per_s": base.gains.k_sigma_per_s * 1.1})
    assert changed.gains.k_sigma_per_s == base.gains.k_sigma_per_s * 1.1
    g = load_gains()
    name = next(iter(vars(g)))
    assert getattr(load_gains(overrides={name: getattr(g, name)}), name) == getattr(g, name)
