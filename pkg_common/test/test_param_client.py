"""param_client (scripts/set_param.sh): set a parameter of a running node from a script."""

import subprocess
import sys

from rostest_util import run_module, start_module


def set_param(*args, timeout=60):
    return subprocess.run([sys.executable, "-m", "pkg_common.param_client", *args],
                          capture_output=True, text=True, timeout=timeout)


def test_set_accept_refuse_and_missing_node(ros_domain):
    controller = start_module("pkg_controllers.controller_node")
    try:
        ok = set_param("controller", "law:=fpt_svd", "fpt_svd.K:=15.0")
        assert ok.returncode == 0, ok.stderr
        assert "set controller law = 'fpt_svd'" in ok.stdout
        refused = set_param("controller", "law:=pid")
        assert refused.returncode == 1
        assert "slotine_li, slotine_li_fixed, fpt_svd" in refused.stderr
        bad_vector = set_param("controller", "slotine_li.gamma:=[0.1, 0.1]")
        assert bad_vector.returncode == 1 and "slotine_li.gamma" in bad_vector.stderr
    finally:
        controller.terminate()
        controller.wait(timeout=30)
    missing = set_param("nobody", "x:=1", "--timeout", "1")
    assert missing.returncode == 3 and "/nobody/set_parameters" in missing.stderr
    assert f"ROS_DOMAIN_ID={ros_domain};" in missing.stderr and "nodes seen:" in missing.stderr


def test_malformed_assignment_is_a_usage_error(ros_domain):
    proc = run_module("pkg_common.param_client")  # no arguments at all
    assert proc.returncode == 2
    proc = set_param("controller", "law=fpt_svd")
    assert proc.returncode == 2 and "NAME:=VALUE" in proc.stderr


def test_values_are_read_as_rcl_reads_them():
    """1e308 is a number to rcl (a float needs no dot), as it is to the nodes' -p: once it was
    read by YAML 1.1 as a string and refused as "must be a number"."""
    from pkg_common.param_client import parse_assignment

    assert parse_assignment("fpt_svd.K:=1e308").value == 1e308
    assert parse_assignment("law:=fpt_svd").value == "fpt_svd"
    assert parse_assignment("slotine_li.gamma:=[0.1, 0.1, 0.001]").value == [0.1, 0.1, 0.001]
    assert parse_assignment("answer_newest:=true").value is True


def test_a_number_out_of_its_range_is_called_so(ros_domain):
    from rostest_util import start_module

    controller = start_module("pkg_controllers.controller_node")
    try:
        done = set_param("controller", "switch_blend:=1e308")
    finally:
        controller.terminate()
        controller.wait(timeout=30)
    assert done.returncode == 1
    assert "'switch_blend' = 1e+308 is invalid: out of range: must be a number in 0..10s" in \
        done.stderr, done.stderr
