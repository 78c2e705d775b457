# campaign round 1, episode 1: replay with
# petrictl run NET --scene nets/blocks3/scene.yaml --perturb episodes/0001/perturb.yaml --seed 1121705475
# (NET: the net of round 1, rounds/r1.yaml)
perturbations:
- {when: during, action: 1, slip: true}
