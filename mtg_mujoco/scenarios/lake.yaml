# A lake: a non-convex shoreline with a bay, and an island (a polygon with a hole, in metres).
# Robots are boats: they cover the water only. The default basis off the empty rectangle is the
# free space's Laplacian eigenfunctions.
name: lake
duration: 300.0
methods: [adaptive, uniform, gaps]

domain:
  kind: polygon            # rectangle | polygon | map
  size: [20.0, 20.0]       # A = [0, Lx] x [0, Ly], which holds the outline [m]
  outline: [[1.0, 3.0], [7.0, 1.0], [14.0, 2.0], [19.0, 6.0], [18.0, 12.0], [13.0, 11.0],
            [11.0, 14.0], [15.0, 18.0], [8.0, 19.0], [2.0, 15.0], [3.0, 9.0]]
  holes:                   # the island
    - [[6.0, 7.0], [9.0, 6.0], [10.0, 9.0], [7.0, 10.0]]

field:
  bumps:                   # in the bay to the north, and off the east shore
    - {center: [9.0, 15.5], sigma: 1.8, amplitude: 1.0}
    - {center: [15.0, 6.0], sigma: 2.0, amplitude: 1.0}

dynamics:
  backend: mujoco
