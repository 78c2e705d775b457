# campaign round 2, episode 2: replay with
# petrictl run NET --scene nets/blocks3/scene.yaml --perturb episodes/0004/perturb.yaml --seed 1538539425
# (NET: the net of round 2, rounds/r2.yaml)
perturbations:
- when: after
  action: 2
  knock: {object: blue, push: 0.7562, toward: 52.3}
