"""Problem.from_dict: malformed input raises ValueError naming the field and the offending item."""

import copy
import json
import math

import pytest

from solver import Problem

BASE = {
    "fps": 60,
    "n_frames": 61,
    "parameters": [
        {"name": "jaw_open", "accel_limit": 120.0, "range_sigmas": 3.0,
         "targets": [{"time": 0.25, "mean": 0.4, "sigma": 0.1, "weight": 0.8},
                     {"time": 0.5, "mean": 0.1, "sigma": 0.05, "weight": 1.0}]},
        {"name": "lip_aperture", "targets": [{"time": 0.3, "mean": 0.0, "sigma": 0.01, "weight": 1.0}],
         "rest_start": 0.1, "rest_end": 0.1, "rise_limit": 4.0, "fall_limit": 5.0,
         "velocity_constraints": [{"time": 0.35, "min": 0.5}], "value_bounds": [{"time": 0.3, "max": 0.02}]},
    ],
}


def mutate(path, value):
    d = copy.deepcopy(BASE)
    target = d
    for key in path[:-1]:
        target = target[key]
    if value is KeyError:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return d


def test_round_trip_through_json():
    p = Problem.from_dict(BASE)
    again = Problem.from_dict(json.loads(json.dumps(p.to_dict())))
    assert again == p
    assert p.parameter("lip_aperture").velocity_constraints[0].min == 0.5
    assert p.duration == pytest.approx(1.0)


@pytest.mark.parametrize("path,value,words", [
    (("fps",), 0, ["fps", "> 0"]),
    (("fps",), -30, ["fps"]),
    (("fps",), math.nan, ["fps", "finite"]),
    (("fps",), "60", ["fps", "number"]),
    (("n_frames",), 2, ["n_frames", "from 3"]),
    (("n_frames",), 10.5, ["n_frames", "integer"]),
    (("n_frames",), KeyError, ["n_frames", "missing"]),
    (("parameters",), [], ["parameters"]),
    (("colour",), "red", ["unknown", "colour"]),
    (("parameters", 0, "targets", 1, "sigma"), -0.1, ["jaw_open", "targets[1]", "sigma"]),
    (("parameters", 0, "targets", 0, "weight"), 1.5, ["jaw_open", "targets[0]", "weight", "[0, 1]"]),
    (("parameters", 0, "targets", 0, "weight"), -0.1, ["jaw_open", "targets[0]", "weight"]),
    (("parameters", 0, "targets", 0, "mean"), math.inf, ["jaw_open", "targets[0]", "mean", "finite"]),
    (("parameters", 0, "targets", 0, "time"), 2.0, ["jaw_open", "targets[0]", "outside the clip"]),
    (("parameters", 0, "targets", 0, "time"), -0.01, ["jaw_open", "targets[0]", "outside the clip"]),
    (("parameters", 0, "targets", 0, "speed"), 1, ["jaw_open", "targets[0]", "unknown", "speed"]),
    (("parameters", 0, "targets", 0, "mean"), KeyError, ["jaw_open", "targets[0]", "mean", "missing"]),
    (("parameters", 0, "accel_limit"), math.nan, ["jaw_open", "accel_limit"]),
    (("parameters", 0, "accel_limit"), -1.0, ["jaw_open", "accel_limit", ">= 0"]),
    (("parameters", 0, "bogus"), 1, ["jaw_open", "unknown", "bogus"]),
    (("parameters", 0, "name"), "", ["name"]),
    (("parameters", 1, "name"), "jaw_open", ["duplicate"]),
    (("parameters", 1, "velocity_constraints", 0, "time"), 5.0, ["lip_aperture", "velocity_constraints[0]", "outside"]),
    (("parameters", 1, "velocity_constraints", 0, "min"), None, ["lip_aperture", "velocity_constraints[0]", "min", "max"]),
    (("parameters", 1, "value_bounds", 0, "min"), 0.5, ["lip_aperture", "value_bounds[0]", "greater than max"]),
    (("parameters", 1, "rest_end"), math.inf, ["lip_aperture", "rest_end"]),
    (("smoothing",), 0.0, ["smoothing", "> 0"]),
])
def test_malformed_input_names_field_and_item(path, value, words):
    with pytest.raises(ValueError) as err:
        Problem.from_dict(mutate(path, value))
    message = str(err.value)
    for word in words:
        assert word in message, f"{word!r} not in {message!r}"


def test_non_object_inputs():
    with pytest.raises(ValueError, match="expected an object"):
        Problem.from_dict([1, 2])
    with pytest.raises(ValueError, match=r"parameters\[0\]: expected an object"):
        Problem.from_dict({"fps": 60, "n_frames": 10, "parameters": ["jaw"]})


@pytest.mark.parametrize("extra,words", [
    ({"value_min": 1.0, "value_max": 0.0}, ["lip_aperture", "value_min", "below value_max"]),
    ({"value_min": 0.2}, ["lip_aperture", "rest_start", "outside value_min"]),
    ({"value_max": math.nan}, ["lip_aperture", "value_max", "finite"]),
])
def test_value_limits_are_validated(extra, words):
    d = copy.deepcopy(BASE)
    d["parameters"][1].update(extra)
    with pytest.raises(ValueError) as err:
        Problem.from_dict(d)
    for word in words:
        assert word in str(err.value)


@pytest.mark.parametrize("path,value,words", [
    (("n_frames",), math.inf, ["n_frames", "integer"]),
    (("n_frames",), math.nan, ["n_frames", "integer"]),
    (("n_frames",), 10 ** 400, ["n_frames", "from 3"]),
    (("fps",), 1e200, ["fps", "at most"]),
    (("parameters", 0, "targets", 0, "mean"), 1e308, ["jaw_open", "mean", "too large"]),
])
def test_absurd_sizes_are_value_errors(path, value, words):
    with pytest.raises(ValueError) as err:
        Problem.from_dict(mutate(path, value))
    for word in words:
        assert word in str(err.value)


def test_unknown_keys_of_mixed_types_and_wrong_item_types():
    d = copy.deepcopy(BASE)
    d[1] = 2
    d["x"] = 3
    with pytest.raises(ValueError, match="unknown key"):
        Problem.from_dict(d)
    with pytest.raises(ValueError, match="n_frames"):
        Problem(fps=25, n_frames=50.0, parameters=Problem.from_dict(BASE).parameters)
    with pytest.raises(ValueError, match=r"parameters\[0\]"):
        Problem(fps=25, n_frames=50, parameters=("jaw",))
