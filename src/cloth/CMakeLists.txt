# The cloth pipeline (thesis 3.3.2 and 4.2), one static library a concern. Each room's public
# headers live in include/graspose/cloth/<room>/ and its tests in tests/cloth/<room>/.
# Rooms depend one way: world <- labels <- dataset <- edges.
add_subdirectory(world)
