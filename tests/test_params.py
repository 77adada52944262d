from pathlib import Path

import pytest

from pipeline.params import GaitParams, gait_params


def test_defaults_and_duration():
    p = GaitParams()
    assert p.control_period == 0.005 and p.single_support == 0.78 and p.swing_height == 0.07
    assert p.duration == pytest.approx(p.initial_rest + 0.2 + 0.78 + p.final_rest)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"control_period": 0}, "control_period must be > 0"),
        ({"single_support": float("nan")}, "single_support must be finite"),
        ({"swing_height": -0.01}, "swing_height must be >= 0"),
        ({"com_tracking": "cog"}, "com_tracking"),
        ({"ik_max_iterations": 0}, "positive integer"),
        ({"preview_horizon": 0.001}, "at least one control_period"),
        ({"control_period": 0.3}, r"double_support \(0.1 s\) must be a whole number of control periods \(0.3 s\)"),
        ({"single_support": 0.7825}, "single_support"),  # 156.5 ticks of 5 ms
    ],
)
def test_invalid_values(kwargs, message):
    with pytest.raises(ValueError, match=message):
        GaitParams(**kwargs)


def test_phases_of_whole_control_periods_are_accepted():
    """0.78 / 0.005 is 156.00000000000003 in floating point: a whole number of ticks all the same."""
    assert GaitParams(control_period=0.01).single_support == 0.78
    assert GaitParams(control_period=0.002, single_support=0.7).control_period == 0.002


def test_params_file_errors(tmp_path):
    path = tmp_path / "params.yaml"
    path.write_text("gait:\n  singel_support: 0.7\n")
    with pytest.raises(ValueError, match="unknown key.*singel_support"):
        gait_params(path)
    path.write_text("gait: [1, 2\n")
    with pytest.raises(ValueError, match="not valid YAML"):
        gait_params(path)
    path.write_text("gait:\n  single_support: 0.6\n")
    assert gait_params(path).single_support == 0.6
    with pytest.raises(ValueError, match="a folder, not a params file"):
        gait_params(tmp_path)
    with pytest.raises(ValueError, match="missing.yaml: no such params file"):
        gait_params(tmp_path / "missing.yaml")
    with pytest.raises(ValueError, match="/dev/null: not a regular file"):  # it exists: not "no such file"
        gait_params("/dev/null")


def test_without_a_path_the_local_params_yaml_or_the_defaults(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert gait_params() == GaitParams()
    (tmp_path / "params.yaml").write_text("gait:\n  swing_height: 0.05\n")
    assert gait_params().swing_height == 0.05


@pytest.mark.parametrize("text, message", [
    ("gait:\n  swing_height: 0.05\nmodle:\n  name: x\n", r"unknown section\(s\) modle; known: robot, gait, demo"),
    ("model:\n  nmae: x\n", r"\[model\]: unknown key\(s\) nmae"),  # read by gait_params: every section is checked
    ("mpc:\n  lmpc: 3\n", r"\[mpc\]: lmpc must be a mapping"),
    ("- gait\n", "expected a mapping of sections"),
])
def test_every_section_is_checked_whichever_is_read(tmp_path, text, message):
    path = tmp_path / "p.yaml"
    path.write_text(text)
    with pytest.raises(ValueError, match=message) as info:
        gait_params(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)


def test_model_grid_params():
    from pipeline.params import ModelParams

    assert ModelParams(clip=0.1, min_samples=None).clip == (0.1,)
    p = ModelParams(clip=[1.0, 0.1], min_samples=[None, 60])
    assert p.clip == (1.0, 0.1) and p.min_samples == (None, 60)
    for kwargs, message in (({"clip": []}, "non-empty"), ({"clip": [0.1, -1.0]}, "clip must be > 0"),
                            ({"min_samples": [0]}, "positive integer"), ({"min_samples": []}, "non-empty"),
                            ({"max_depth": 0}, "max_depth"), ({"max_depth": 2.5}, "max_depth")):
        with pytest.raises(ValueError, match=message):
            ModelParams(**kwargs)
    assert ModelParams(max_depth=None).max_depth is None


def test_demo_slice_and_mpc_sections(tmp_path):
    from pipeline.params import MPCParams, PushParams, demo_params, mpc_params, slice_params

    path = tmp_path / "params.yaml"
    path.write_text(
        "demo:\n  step: [0, 0.17, 0.3, 0.2]\nslice:\n  resolution: [5, 4]\n"
        "mpc:\n  lmpc:\n    horizon: 50\n  duration: 2\n  drift_iterations: [2, 3]\n"
        "  walks:\n    - {name: a, plan: turning, push: {time: 1, velocity: [0, 0.1]}}\n    - "
        "{name: b, plan: lateral}\n"
    )
    assert demo_params(path).step == (0.0, 0.17, 0.3, 0.2)
    s = slice_params(path)
    assert s.resolution == (5, 4) and s.start == (0.0, 0.17) and s.x_e == (-0.45, 0.45)
    m = mpc_params(path)
    assert m.lmpc.horizon == 50 and m.lmpc.period == 0.02 and m.duration == 2.0 and m.bench_repeats == 3
    assert m.drift_iterations == (2, 3)
    assert [(w.name, w.plan) for w in m.walks] == [("a", "turning"), ("b", "lateral")]
    assert m.walks[0].push == PushParams(1.0, (0.0, 0.1)) and m.walks[1].push is None
    assert [w.name for w in MPCParams().walks] == ["straight"]


@pytest.mark.parametrize("text, message", [
    ("demo:\n  stp: [0, 0.17, 0.2, 0.17]\n", r"\[demo\]: unknown key\(s\) stp"),
    ("demo:\n  step: [0, 0.17, 0.2]\n", r"\[demo\]: step must be a list of 4"),
    ("slice:\n  resolution: [1, 5]\n", r"\[slice\]: resolution needs at least 2 x 2 points"),
    ("slice:\n  strat: [0, 0.17]\n", r"\[slice\]: unknown key\(s\) strat"),
    ("mpc:\n  duraton: 3\n", r"\[mpc\]: unknown key\(s\) duraton"),
    ("mpc:\n  lmpc:\n    horizn: 10\n", r"\[mpc\]: lmpc: unknown key\(s\) horizn"),
    ("mpc:\n  drift_iterations: []\n", r"\[mpc\]: drift_iterations must be a non-empty list"),
    ("mpc:\n  bench_repeats: 0\n", r"\[mpc\]: bench_repeats must be a positive integer"),
    ("mpc:\n  walks:\n    - {name: a}\n", r"\[mpc\]: walks\[0\]: missing key\(s\) plan"),
    ("mpc:\n  walks:\n    - {name: a, plan: moonwalk}\n", r"walks\[0\]: plan must be one of straight, turning"),
    ("mpc:\n  walks:\n    - {name: a, plan: straight, push: {tme: 1, velocity: [0, 1]}}\n",
     r"walks\[0\]: push: unknown key\(s\) tme"),
    ("mpc:\n  walks:\n    - {name: a, plan: straight, push: {time: 1, velocity: [0]}}\n",
     r"walks\[0\]: push: velocity must be a list of 2"),
    ("mpc:\n  walks:\n    - {name: a, plan: straight}\n    - {name: a, plan: turning}\n", "walk names must be unique"),
])
def test_demo_slice_and_mpc_errors(tmp_path, text, message):
    from pipeline.params import demo_params, mpc_params, slice_params

    path = tmp_path / "params.yaml"
    path.write_text(text)
    read = {"demo": demo_params, "slice": slice_params, "mpc": mpc_params}[text.split(":")[0]]
    with pytest.raises(ValueError, match=message) as info:
        read(path)
    assert "\n" not in str(info.value)


def test_base_files_are_deep_merged(tmp_path):
    from pipeline.params import load_yaml, mpc_params

    (tmp_path / "base.yaml").write_text("gait:\n  swing_height: 0.05\n  single_support: 0.7\n"
                                       "mpc:\n  lmpc:\n    horizon: 40\n    period: 0.03\n  drift_iterations: [2, 3]\n")
    (tmp_path / "presets").mkdir()
    preset = tmp_path / "presets" / "p.yaml"
    preset.write_text("base: ../base.yaml\ngait:\n  swing_height: 0.06\nmpc:\n  lmpc:\n    horizon: 50\n"
                      "  drift_iterations: [5]\n")
    data = load_yaml(preset)
    assert "base" not in data
    assert data["gait"] == {"swing_height": 0.06, "single_support": 0.7}
    assert data["mpc"] == {"lmpc": {"horizon": 50, "period": 0.03}, "drift_iterations": [5]}  # lists replaced
    assert mpc_params(preset).lmpc.period == 0.03


@pytest.mark.parametrize("base, message", [
    ("missing.yaml", "missing.yaml: no such params file"),
    ("p.yaml", "circular base"),
    ("[1]", "base must be the path of a params file"),
])
def test_bad_base(tmp_path, base, message):
    from pipeline.params import load_yaml

    (tmp_path / "p.yaml").write_text(f"base: {base}\n")
    with pytest.raises(ValueError, match=message):
        load_yaml(tmp_path / "p.yaml")


def test_presets_hold_only_their_differences_from_params_yaml():
    from pathlib import Path

    import yaml

    from pipeline.params import load_yaml

    repo = Path(__file__).resolve().parents[1]
    full = yaml.safe_load((repo / "params.yaml").read_text())

    def leaves(d, prefix=()):
        for k, v in d.items():
            yield from leaves(v, (*prefix, k)) if isinstance(v, dict) else [((*prefix, k), v)]

    def get(d, keys):
        for k in keys:
            d = d[k]
        return d

    presets = sorted((repo / "presets").glob("*.yaml"))
    assert presets
    for path in presets:
        raw = yaml.safe_load(path.read_text())
        assert raw.pop("base") == "../params.yaml", path
        merged = load_yaml(path)
        for keys, value in leaves(raw):
            assert get(full, keys) != value, (path.name, keys)  # a copy of params.yaml's value would drift
            assert get(merged, keys) == value


def test_giant_budgets_and_chunks_are_refused_and_command_line_values_are_named_as_such(tmp_path):
    """#13 item 7: a 10^12 budget sat silent, a 10^11 chunk raised MemoryError, and a flag's bad value was
    blamed on params.yaml."""
    from pipeline.params import MAX_SAMPLES, refine_params, sample_params

    with pytest.raises(ValueError, match=r"^command line \(--budget\): budget 1000000000000 is above 10 000 000"):
        sample_params(None, budget=10**12)
    with pytest.raises(ValueError, match=r"^command line \(--chunk-size\): chunk_size 100000000000 is above 65 536"):
        sample_params(None, chunk_size=10**11)
    with pytest.raises(ValueError, match=r"^command line \(--budget\): budget"):
        refine_params(None, budget=MAX_SAMPLES + 1)
    assert sample_params(None, budget=MAX_SAMPLES).budget == MAX_SAMPLES
    bad = tmp_path / "p.yaml"
    bad.write_text("sample: {budget: 0}\n")
    with pytest.raises(ValueError, match=r"^.*p.yaml \[sample\]: budget must be a positive integer"):
        sample_params(bad, seed=3)  # the file's value, not the option's


def test_refine_lookahead_is_true_or_false_from_the_file_or_the_command_line(tmp_path):
    from pipeline.params import refine_params

    # opt-in: the 2010 rule as published by default
    assert refine_params(Path(__file__).resolve().parents[1] / "params.yaml").lookahead is False
    path = tmp_path / "p.yaml"
    path.write_text("refine: {lookahead: true}\n")
    assert refine_params(path).lookahead is True
    assert refine_params(path, lookahead=False).lookahead is False  # --no-lookahead
    path.write_text("refine: {lookahead: 1}\n")
    with pytest.raises(ValueError, match=r"p.yaml \[refine\]: lookahead must be true or false, got 1"):
        refine_params(path)
