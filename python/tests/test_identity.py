"""The same call through Python and through the CLI gives bit-identical numbers."""

from __future__ import annotations

import json

import numpy as np
import pytest

import hybridsim

# (model, its forcing-strength parameter): μ̄ for the pendulum, F for Duffing.
FORCING = [("pendulum", "mu_bar"), ("duffing", "force")]
STRENGTHS = [0.7, 1.2]


def parse_csv(text: str) -> tuple[np.ndarray, list[str]]:
    """The CLI's CSV: `#` comments, a header, rows of shortest round-trip numbers."""
    lines = [line for line in text.splitlines() if not line.startswith("#")]
    columns = lines[0].split(",")
    rows = [[float(v) for v in line.split(",")] for line in lines[1:]]
    return np.array(rows, dtype=np.float64), columns


def flag(name: str) -> str:
    return "--" + name.replace("_", "-")


@pytest.mark.parametrize("model,forcing", FORCING)
@pytest.mark.parametrize("strength", STRENGTHS)
@pytest.mark.parametrize("system", ["both", "hybrid", "reference"])
def test_simulate_matches_cli(cli, model, forcing, strength, system):
    args = ["--t-end", "200", "--dt-out", "0.25"]
    code, out, err = cli(
        "simulate", "--model", model, flag(forcing), str(strength), "--system", system, *args
    )
    assert code == 0, err
    expected, expected_columns = parse_csv(out)
    data, columns = hybridsim.simulate(
        model, system, t_end=200, dt_out=0.25, **{forcing: strength}
    )
    assert columns == expected_columns
    assert data.shape == expected.shape == (801, len(columns))
    # Bit for bit (np.array_equal would let -0.0 equal 0.0).
    assert data.tobytes() == expected.tobytes()


@pytest.mark.parametrize("model,forcing", FORCING)
@pytest.mark.parametrize("strength", STRENGTHS)
def test_compare_matches_cli_json(cli, model, forcing, strength):
    settings = {"t_end": 400.0, "transient": 100.0, "l2_time": 200.0}
    args = [a for k, v in settings.items() for a in (flag(k), str(v))]
    code, out, err = cli("compare", "--json", "--model", model, flag(forcing), str(strength), *args)
    assert code == 0, err
    expected = json.loads(out)
    result = hybridsim.compare(model, **settings, **{forcing: strength})
    # The same keys in the same order, at every level, and the same values:
    # json.loads reads the shortest round-trip digits back to the same doubles.
    assert json.dumps(result) == json.dumps(expected)
    assert list(result) == list(expected)
    assert {"parameters", "settings", "reference", "hybrid", "errors", "case"} <= set(result)


def test_simulate_frame_equals_array():
    pandas = pytest.importorskip("pandas")
    data, columns = hybridsim.simulate("duffing", "hybrid", t_end=5, dt_out=0.5, force=0.7)
    frame = hybridsim.simulate("duffing", "hybrid", t_end=5, dt_out=0.5, force=0.7, as_frame=True)
    assert isinstance(frame, pandas.DataFrame)
    assert list(frame.columns) == columns
    assert frame.to_numpy().tobytes() == data.tobytes()


def test_lyapunov_spectrum_is_compares():
    """lyapunov_spectrum uses compare's settings: the same exponents, both systems."""
    settings = {"t_end": 300.0, "transient": 100.0}
    c = hybridsim.compare(**settings, l2_time=50.0, mu_bar=1.2)
    for system in ("reference", "hybrid"):
        s = hybridsim.lyapunov_spectrum(system=system, **settings, mu_bar=1.2)
        assert s["exponents"] == c[system]["exponents"]
        assert s["exponents_stderr"] == c[system]["exponents_stderr"]


def test_poincare_section_is_stroboscopic():
    """One point per forcing period 2π/Ω after the transient, angle wrapped to (−π, π]."""
    omega = 1.0
    data, columns = hybridsim.poincare_section(t_end=300, transient=100, omega=omega)
    assert columns == ["tau", "theta", "omega"]
    period = 2 * np.pi / omega
    k = np.round(data[:, 0] / period)
    assert np.allclose(data[:, 0], k * period, rtol=0, atol=1e-9)
    assert k[0] == np.ceil(100 / period) and k[-1] == np.floor(300 / period)
    assert np.all(np.diff(k) == 1)
    assert np.all(np.abs(data[:, 1]) <= np.pi)
    # The section's count is compare's section_points for the same run.
    c = hybridsim.compare(t_end=300, transient=100, l2_time=50)
    assert c["reference"]["section_points"] == len(data)


def test_params_match_cli(cli):
    for model in hybridsim.models():
        code, out, err = cli("params", "--model", model, "--json")
        assert code == 0, err
        registry = hybridsim.params(model)
        # The named parts (`choices`) included: the CLI lists them too.
        assert registry["choices"]
        assert [registry] == json.loads(out)


@pytest.mark.parametrize("system", ["both", "hybrid"])
def test_exact_delay_simulate_matches_cli(cli, system):
    """delay_model="exact": the method-of-steps hybrid, bit for bit the CLI's
    (at Lc = 0.9, where the hybrid tolerates τd = 0.02)."""
    code, out, err = cli(
        "simulate", "--system", system, "--mu-bar", "0.7", "--l-c", "0.9", "--delay", "0.02",
        "--delay-model", "exact", "--t-end", "20", "--dt-out", "0.25",
    )
    assert code == 0, err
    expected, expected_columns = parse_csv(out)
    data, columns = hybridsim.simulate(
        system=system, t_end=20, dt_out=0.25, mu_bar=0.7, l_c=0.9, delay=0.02,
        delay_model="exact",
    )
    assert columns == expected_columns
    assert data.shape == expected.shape == (81, len(columns))
    assert data.tobytes() == expected.tobytes()


def test_exact_delay_compare_matches_cli_json(cli):
    settings = {"t_end": 300.0, "transient": 100.0, "l2_time": 50.0}
    args = [a for k, v in settings.items() for a in (flag(k), str(v))]
    params = ["--l-c", "0.9", "--delay", "0.05", "--delay-model", "exact"]
    code, out, err = cli("compare", "--json", *params, *args)
    assert code == 0, err
    result = hybridsim.compare(**settings, l_c=0.9, delay=0.05, delay_model="exact")
    assert json.dumps(result) == json.dumps(json.loads(out))
    assert len(result["hybrid"]["exponents"]) == 1


def test_a_diverging_delay_is_a_value_error():
    with pytest.raises(ValueError, match="unstable hybrid.*critical delay 0.00108633"):
        hybridsim.simulate(t_end=1, delay=0.05, pade_order=6)
    with pytest.raises(ValueError, match="unstable hybrid"):
        hybridsim.simulate(t_end=1, delay=0.05, delay_model="exact")
