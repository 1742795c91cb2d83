"""Joint, node and topic names of the graph (DESIGN: The graph). No rclpy."""

JOINT_NAMES = ("pendulum_1", "pendulum_2", "cart")

JOINT_STATES = "/joint_states"
JOINT_COMMANDS = "/joint_commands"
DISTURBANCE = "/disturbance"
FRICTION = "/plant/friction"
REFERENCE = "/controller/reference"
INTERNALS = "/controller/internals"
CLOCK = "/clock"
GRAPH_TOPICS = (JOINT_STATES, JOINT_COMMANDS, FRICTION, DISTURBANCE, REFERENCE, INTERNALS,
                CLOCK)
NODES = ("plant", "controller", "disturbance", "recorder")
