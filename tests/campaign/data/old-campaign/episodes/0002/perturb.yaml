# campaign round 1, episode 2: replay with
# petrictl run NET --scene nets/blocks3/scene.yaml --perturb episodes/0002/perturb.yaml --seed 1930575032
# (NET: the net of round 1, rounds/r1.yaml)
perturbations:
- when: after
  action: 1
  knock: {object: red, push: 0.565, toward: 130.6}
