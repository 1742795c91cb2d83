"""Plumbing shared by the lab's nodes: names, parameter checks, the JointState wire format,
the node runner. Only the modules for nodes import rclpy (runner, parameters, messages,
param_client); names, validation and wire never do."""
