# Benchmarks (not tests): build with -DGRASPOSE_BUILD_BENCH=ON; results go to docs/BENCHMARKS.md.
find_package(benchmark REQUIRED)

# graspose_bench(NAME <name> SOURCES <cpp...> DEPS <targets...>)
function(graspose_bench)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;DEPS" ${ARGN})
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_DEPS} benchmark::benchmark)
  target_compile_options(${ARG_NAME} PRIVATE ${GRASPOSE_WARNINGS})
endfunction()

graspose_bench(NAME render_bench SOURCES render_bench.cpp DEPS graspose::sim graspose::core)
graspose_bench(NAME augment_bench SOURCES augment_bench.cpp DEPS graspose::rigid_augment graspose::io graspose::core)
# Plain executable (prints JSON, no google-benchmark main); run through bench/ape_compare.sh.
graspose_bench(NAME ape_compare_bench SOURCES ape_compare_bench.cpp DEPS graspose::rigid_ape graspose::learn graspose::core)
graspose_bench(NAME cloth_world_bench SOURCES cloth_world_bench.cpp DEPS graspose::cloth_dataset graspose::core)
# Plain executable: the dataset-size plot of bench/cloth_dataset_size.sh.
graspose_bench(NAME cloth_size_plot SOURCES cloth_size_plot.cpp DEPS graspose::learn graspose::io graspose::core)
graspose_bench(NAME ape_scaling_plot SOURCES ape_scaling_plot.cpp DEPS graspose::learn graspose::core)
# Plain executable: edge classification time and accuracy per patch budget.
graspose_bench(NAME cloth_edges_bench SOURCES cloth_edges_bench.cpp DEPS graspose::cloth_train graspose::io graspose::core opencv_imgcodecs)
# The next-best-view policy's action time (encoder, estimator, actor).
graspose_bench(NAME nbv_policy_bench SOURCES nbv_policy_bench.cpp DEPS graspose::nbv_agent graspose::core)
