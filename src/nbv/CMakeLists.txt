# The next-best-view pipeline (thesis ch. 5), one static library a concern, mirrored under
# include/graspose/nbv/<room>/ and tests/nbv/. world: the arm, the wrist camera, the cube and the
# occluders.
add_subdirectory(world)
