# Scenario 'exact': exact model, no friction or disturbance (Fig. 2).
# ROS 2 parameter file, one section per node; scripts/run_experiment.sh passes it to each.
plant:
  ros__parameters:
    model: paper
    friction: false
    use_disturbance: false
    dt: 0.001
controller:
  ros__parameters:
    model:
      M: 5.0
      m1: 6.0
      m2: 4.0
disturbance:
  ros__parameters:
    profile: none
