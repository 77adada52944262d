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
    ],
)
def test_invalid_values(kwargs, message):
    with pytest.raises(ValueError, match=message):
        GaitParams(**kwargs)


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
    assert gait_params(tmp_path / "missing.yaml") == GaitParams()


def test_model_grid_params():
    from pipeline.params import ModelParams

    assert ModelParams(clip=0.1, min_samples=None).clip == (0.1,)
    p = ModelParams(clip=[1.0, 0.1], min_samples=[None, 60])
    assert p.clip == (1.0, 0.1) and p.min_samples == (None, 60)
    for kwargs, message in (({"clip": []}, "non-empty"), ({"clip": [0.1, -1.0]}, "clip must be > 0"),
                            ({"min_samples": [0]}, "positive integer"), ({"min_samples": []}, "non-empty")):
        with pytest.raises(ValueError, match=message):
            ModelParams(**kwargs)
