# campaign round 2, episode 1: replay with
# petrictl run NET --scene nets/blocks3/scene.yaml --perturb episodes/0003/perturb.yaml --seed 1070606992
# (NET: the net of round 2, rounds/r2.yaml)
perturbations:
- when: during
  action: 3
  misplace:
    offset: [0.062, -0.0643]
    yaw: 17.3687
