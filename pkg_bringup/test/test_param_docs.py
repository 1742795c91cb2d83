"""docs/parameters.md lists exactly what the nodes declare, with their defaults."""

from pathlib import Path

from pkg_bringup.param_docs import render

DOC = Path(__file__).resolve().parents[2] / "docs" / "parameters.md"


def test_the_parameter_reference_is_what_the_nodes_declare():
    assert DOC.read_text() == render(), (
        "docs/parameters.md differs from the nodes' declarations: run "
        "python -m pkg_bringup.param_docs > docs/parameters.md")


def test_it_names_a_parameter_of_each_node_that_the_readme_relies_on():
    text = DOC.read_text()
    for name in ("command_timeout", "stale_action", "max_error", "max_publishers",
                 "max_bag_size", "fpt_svd.alpha_max", "profile", "wait_for_subscribers"):
        assert f"| `{name}` |" in text, name


def test_every_scenario_file_is_in_the_scenarios_reference():
    root = Path(__file__).resolve().parents[2]
    text = (root / "docs" / "scenarios.md").read_text()
    names = sorted(p.stem for p in (root / "pkg_bringup" / "config").glob("*.yaml"))
    assert names and all(f"| `{name}` |" in text for name in names), names
