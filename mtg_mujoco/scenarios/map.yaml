# Your own field, from an image: a plume spreading along a bending river from a source near the
# west edge, and a fainter seep to the north-east (scripts/make_map.py drew map.png, 80 x 80).
# The image is stretched over A as seen: its top row is the far edge y = Ly, light is high.
# Every other key takes the defaults of docs/method.md (see static.yaml for all of them).
name: map
duration: 300.0
methods: [gaps, adaptive, uniform, lawnmower, voronoi]

field:
  kind: grid               # bumps | grid | random | python
  file: map.png            # .npy, .csv, .png or .jpg; a path relative to this file, or absolute
  scale: 1.0               # the field's peak value [phi units]

dynamics:
  backend: mujoco

video:
  heatmap: model           # model (phi_hat) | target (mu) | truth (phi)
