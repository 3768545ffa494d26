# The rigid-object pipeline (thesis 3.3.1 and 4.1), one static library a concern. Each room's
# public headers live in include/graspose/rigid/<room>/ and its tests in tests/rigid/<room>/.
# Rooms depend one way: object <- board <- capture; object <- eval <- sim (with board);
# augment (alone); ape <- object, augment, eval. Only ape links libtorch.
add_subdirectory(object)
add_subdirectory(board)
add_subdirectory(eval)
add_subdirectory(capture)
add_subdirectory(augment)
add_subdirectory(sim)
add_subdirectory(ape)
