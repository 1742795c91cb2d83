# Scenario 'disturbance': rough model + the multisine disturbance (Figs. 7-10).
# ROS 2 parameter file, one section per node; scripts/run_experiment.sh passes it to each.
plant:
  ros__parameters:
    model: paper
    friction: false
    use_disturbance: true
    dt: 0.001
controller:
  ros__parameters:
    model:
      M: 2.5
      m1: 2.4
      m2: 1.2
disturbance:
  ros__parameters:
    profile: multisine
