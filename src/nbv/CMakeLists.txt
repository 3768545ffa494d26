# The next-best-view pipeline (thesis ch. 5), one static library a concern, mirrored under
# include/graspose/nbv/<room>/ and tests/nbv/<room>/. Rooms depend one way: world (the arm, the
# wrist camera, the cube, the occluders); reward (eq. 5.1) on world; policy (the baselines and
# the episode score) on both; estimator (the cube's pose network and its rendered views) on
# those; agent (the task as an rl::Env, episodes of every policy, Table 5.1's scores) on all.
add_subdirectory(world)
add_subdirectory(reward)
add_subdirectory(policy)
add_subdirectory(estimator)
add_subdirectory(agent)
