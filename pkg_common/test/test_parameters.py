"""What users type: integers for floats, strings for bools, misspelled names, malformed ROS
arguments. Each refusal is one line naming the parameter (or the argument), no traceback."""

import subprocess
import sys

import pytest
from pkg_common.validation import ParameterError, coerce
from rostest_util import run_module


def test_coerce_takes_integers_for_floats_and_nothing_else():
    assert coerce("duration", 5, "float") == 5.0 and isinstance(coerce("d", 5, "float"), float)
    assert coerce("gamma", [1, 2, 3], "float_list") == [1.0, 2.0, 3.0]
    with pytest.raises(ParameterError, match="'friction' = 'maybe' .* true or false"):
        coerce("friction", "maybe", "bool")
    with pytest.raises(ParameterError, match="'dt'"):
        coerce("dt", True, "float")  # a bool is not a number here
    with pytest.raises(ParameterError, match="integer"):
        coerce("min_subscribers", 2.5, "int")


def refused(proc, *words):
    """Exit 2, one line on stderr that names every word, and no traceback."""
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr and all(w in lines[0] for w in words), lines[0]


@pytest.mark.parametrize("module, arg, words", [
    ("pkg_plant.plant_node", "dt:=0", ("'dt'", "0.0", "> 0")),
    ("pkg_plant.plant_node", "duration:=-1", ("'duration'", ">= 0")),
    ("pkg_plant.plant_node", "friction:=maybe", ("'friction'", "maybe", "true or false")),
    ("pkg_controllers.controller_node", "slotine_li.kd:=-1", ("'slotine_li.kd'", "-1.0")),
    ("pkg_controllers.controller_node", "model.m1:=0", ("'model.m1'", "0.0")),
    ("pkg_controllers.controller_node", "law:=5", ("'law'", "string")),
])
def test_a_wrongly_typed_or_out_of_range_value_is_one_line_and_exit_2(ros_domain, module, arg,
                                                                        words):
    refused(run_module(module, "-p", arg, timeout=60), *words)


def test_an_integer_for_a_float_parameter_is_that_float(ros_domain, tmp_path):
    params = tmp_path / "p.yaml"
    params.write_text("plant:\n  ros__parameters:\n    effort_limit: 500\n")
    proc = run_module("pkg_plant.plant_node", "--params-file", str(params), "-p", "duration:=1",
                      "-p", "sync:=realtime", "-p", "min_subscribers:=0", "-p", "dt:=1",
                      timeout=60)
    assert proc.returncode == 2 and "'dt' = 1.0" in proc.stderr  # 1 s steps: over 0.1 s
    proc = run_module("pkg_plant.plant_node", "--params-file", str(params), "-p", "duration:=1",
                      "-p", "sync:=realtime", "-p", "min_subscribers:=0", timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "duration=1.0" in proc.stderr and "1000 steps" in proc.stderr


def test_a_misspelled_parameter_is_named_with_the_nearest(ros_domain):
    proc = run_module("pkg_plant.plant_node", "-p", "durration:=0.05", "-p", "sync:=realtime",
                      "-p", "min_subscribers:=0", timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "'durration' is not a parameter of plant" in proc.stderr
    assert "did you mean 'duration'?" in proc.stderr


@pytest.mark.parametrize("args, quoted", [
    (["-p", "bag:="], "'-p bag:='"), (["-p", "dt"], "'-p dt'"),
    (["--params-file", "/no/such.yaml"], "'--params-file /no/such.yaml'"),
])
def test_malformed_ros_arguments_are_quoted_in_one_line(ros_domain, args, quoted):
    proc = subprocess.run([sys.executable, "-m", "pkg_mcap.replay_node", "--ros-args", *args],
                          capture_output=True, text=True, timeout=60)
    refused(proc, quoted, "malformed ROS arguments")


def test_run_time_set_takes_an_integer_and_refuses_a_string(ros_domain):
    from rostest_util import start_module

    controller = start_module("pkg_controllers.controller_node")
    try:
        ok = subprocess.run([sys.executable, "-m", "pkg_common.param_client", "controller",
                             "slotine_li.kd:=5"], capture_output=True, text=True, timeout=60)
        assert ok.returncode == 0, ok.stderr
        assert "set controller slotine_li.kd = 5" in ok.stdout
        bad = subprocess.run([sys.executable, "-m", "pkg_common.param_client", "controller",
                              "slotine_li.kd:=abc"], capture_output=True, text=True, timeout=60)
        assert bad.returncode == 1
        assert "'slotine_li.kd' = 'abc' is invalid: must be a number" in bad.stderr
    finally:
        controller.terminate()
        controller.wait(timeout=30)
