# The cloth pipeline (thesis 3.3.2 and 4.2), one static library a concern. Each room's public
# headers live in include/graspose/cloth/<room>/ and its tests in tests/cloth/<room>/.
# Rooms depend one way: edges (depth only, runs on real images) and labels stand alone; world
# renders the simulated cloth; dataset films it with both; detect (the edge detectors, depth
# only) builds on edges; train trains and scores them on datasets; corners types the lateral
# corners from classified edges (depth only); unfold plans and acts in the world and scores it.
add_subdirectory(edges)
add_subdirectory(labels)
add_subdirectory(world)
add_subdirectory(dataset)
add_subdirectory(detect)
add_subdirectory(train)
add_subdirectory(corners)
add_subdirectory(unfold)
