"""Bring-up of the lab: one run of the graph, the paper's study, sweeps; the scenarios are
config/<scenario>.yaml, installed to share/pkg_bringup/config."""
