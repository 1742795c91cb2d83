"""Offline analysis of recorded runs: aligned data, metrics, figures, report, claims. Never
imports rclpy: it reads bags with pkg_mcap.reader, which is plain Python."""
