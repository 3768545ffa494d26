#include "graspose/nbv/estimator/cube_views.h"

#include <chrono>
#include <cmath>
#include <cstring>
#include <opencv2/imgproc.hpp>

#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/process.h"
#include "graspose/core/random.h"
#include "graspose/io/atomic_file.h"
#include "graspose/io/config_archive.h"
#include "graspose/io/json_config.h"
#include "graspose/io/run_folder.h"
#include "graspose/nbv/reward/reward.h"

namespace graspose::nbv {
namespace {

namespace fs = std::filesystem;

constexpr char kMagic[8] = {'G', 'P', 'C', 'V', '1', 0, 0, 0};
constexpr const char* kIndexFile = "cube_views.json";
constexpr int kAttemptsPerView = 64;

fs::path ShardPath(const fs::path& dir, int shard) {
  char name[32];
  std::snprintf(name, sizeof(name), "shard_%04d.bin", shard);
  return dir / name;
}

template <typename T>
void Append(std::string* bytes, const T& value) {
  bytes->append(reinterpret_cast<const char*>(&value), sizeof(T));
}

// Renders view `index`, or returns false (and counts why) when no attempt gives one.
bool MakeView(const CubeViewsConfig& config, int index, ArmWorld& world, CubeView* view,
              CubeViewsSummary* summary) {
  ArmWorldConfig sampler = config.world;
  sampler.occluders = index % 3;
  for (int attempt = 0; attempt < kAttemptsPerView; ++attempt) {
    const uint64_t seed =
        core::MixSeed(core::MixSeed(config.seed) ^ ((static_cast<uint64_t>(index) << 8) | attempt));
    const NbvScenario scenario = SampleScenario(sampler, seed);
    NbvScenario cube_only = scenario;
    cube_only.occluders.clear();
    core::Rng rng(core::MixSeed(seed ^ 0x5649455700000000ULL));
    const geometry::RigidTransform around = RandomView(cube_only, rng, config.ranges);
    Eigen::Vector3d jitter;
    do {
      jitter = Eigen::Vector3d(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1));
    } while (jitter.norm() > 1.0);
    const Eigen::Vector3d aim = scenario.X_WO.translation() + config.aim_jitter_m * jitter;
    world.Reset(scenario);
    const ArmWorld::Placement placement = world.PlaceTool(ViewPose(around.translation(), aim));
    if (placement == ArmWorld::Placement::kUnreachable) {
      ++summary->unreachable;
      continue;
    }
    if (placement == ArmWorld::Placement::kColliding) {
      ++summary->colliding;
      continue;
    }
    const sim::RenderResult image = world.RenderWrist();
    const sim::CameraView camera = world.WristView();
    const CubeVisibility visibility =
        MeasureVisibility(scenario, camera, image.depth_m, RewardConfig{});
    cv::resize(image.rgb, view->image, cv::Size(config.image_px, config.image_px), 0, 0,
               cv::INTER_AREA);
    view->R_CO = camera.X_WC.rotation().transpose() * scenario.X_WO.rotation();
    view->visible_fraction = visibility.fraction;
    view->red_fraction = visibility.red_fraction;
    view->scenario_seed = seed;
    if (visibility.fraction == 0.0) ++summary->cube_hidden;
    return true;
  }
  return false;
}

std::string ShardBytes(const std::vector<CubeView>& views, int image_px) {
  std::string bytes(kMagic, sizeof(kMagic));
  Append(&bytes, static_cast<int64_t>(views.size()));
  Append(&bytes, static_cast<int64_t>(image_px));
  for (const CubeView& view : views) {
    const cv::Mat image = view.image.isContinuous() ? view.image : view.image.clone();
    bytes.append(reinterpret_cast<const char*>(image.data), image.total() * 3);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) Append(&bytes, view.R_CO(r, c));
    }
    Append(&bytes, view.visible_fraction);
    Append(&bytes, view.red_fraction);
    Append(&bytes, view.scenario_seed);
  }
  return bytes;
}

std::vector<CubeView> ReadShard(const fs::path& path, int image_px) {
  const std::string bytes = io::ReadFileToString(path);
  size_t offset = 0;
  const auto read = [&](void* to, size_t count) {
    GRASPOSE_CHECK_RUNTIME(offset + count <= bytes.size(), core::Quote(path.string())
                                                               << " is truncated");
    std::memcpy(to, bytes.data() + offset, count);
    offset += count;
  };
  char magic[sizeof(kMagic)];
  read(magic, sizeof(magic));
  GRASPOSE_CHECK_RUNTIME(std::memcmp(magic, kMagic, sizeof(kMagic)) == 0,
                         core::Quote(path.string()) << " is not a cube view shard (GPCV1)");
  int64_t count = 0, size = 0;
  read(&count, sizeof(count));
  read(&size, sizeof(size));
  GRASPOSE_CHECK_RUNTIME(count >= 0 && count <= 100000 && size == image_px,
                         core::Quote(path.string()) << " holds " << count << " views of " << size
                                                    << " px; expected " << image_px << " px");
  std::vector<CubeView> views(static_cast<size_t>(count));
  for (CubeView& view : views) {
    view.image = cv::Mat(image_px, image_px, CV_8UC3);
    read(view.image.data, view.image.total() * 3);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) read(&view.R_CO(r, c), sizeof(double));
    }
    read(&view.visible_fraction, sizeof(double));
    read(&view.red_fraction, sizeof(double));
    read(&view.scenario_seed, sizeof(uint64_t));
  }
  GRASPOSE_CHECK_RUNTIME(offset == bytes.size(), core::Quote(path.string())
                                                     << " has bytes after its views");
  return views;
}

}  // namespace

void CubeViewsConfig::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(views >= 1 && views <= 1000000, "views must be in [1, 1e6], got " << views);
  GRASPOSE_CHECK_ARG(image_px >= 16 && image_px <= 256,
                     "image_px must be in [16, 256], got " << image_px);
  GRASPOSE_CHECK_ARG(seed < (uint64_t{1} << 63), "seed must be below 2^63, got " << seed);
  ranges.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(aim_jitter_m >= 0.0 && aim_jitter_m <= 0.1,
                     "aim_jitter_m must be in [0, 0.1] m, got " << aim_jitter_m);
  GRASPOSE_CHECK_ARG(shard_size >= 1 && shard_size <= 100000,
                     "shard_size must be in [1, 100000], got " << shard_size);
  world.ValidateOrThrow();
}

template <typename Archive>
void Serialize(Archive& a, CubeViewsConfig& c) {
  a.Field("views", c.views);
  a.Field("image_px", c.image_px);
  a.Field("seed", c.seed);
  a.Object("ranges", c.ranges);
  a.Field("aim_jitter_m", c.aim_jitter_m);
  a.Field("shard_size", c.shard_size);
  a.Object("world", c.world);
}
GRASPOSE_INSTANTIATE_SERIALIZE(CubeViewsConfig);

nlohmann::json ToJson(const CubeViewsConfig& config) { return io::WriteConfig(config); }

CubeViewsConfig CubeViewsConfigFromJson(const nlohmann::json& json, const std::string& source) {
  return io::ReadConfig<CubeViewsConfig>(json, source);
}

nlohmann::json ToJson(const CubeViewsSummary& summary) {
  return {{"views", summary.views},
          {"views_this_run", summary.views_this_run},
          {"unreachable", summary.unreachable},
          {"colliding", summary.colliding},
          {"cube_hidden", summary.cube_hidden},
          {"seconds", summary.seconds},
          {"interrupted", summary.interrupted}};
}

CubeViewsSummary GenerateCubeViews(const CubeViewsConfig& config, const fs::path& dir,
                                   const core::ProgressOptions& progress) {
  config.ValidateOrThrow();
  io::RunFolderOptions folder;
  folder.config_file = "cube_views_config.json";
  folder.what = "a cube view set";
  io::OpenRunFolder(dir, ToJson(config), folder);
  const auto start = std::chrono::steady_clock::now();
  CubeViewsSummary summary;
  ArmWorld world(config.world);
  const int shards = (config.views + config.shard_size - 1) / config.shard_size;
  core::ProgressBar bar("cube views", config.views, progress);
  for (int shard = 0; shard < shards; ++shard) {
    const int first = shard * config.shard_size;
    const int last = std::min(config.views, first + config.shard_size);
    if (fs::exists(ShardPath(dir, shard))) {
      bar.Set(last);
      continue;
    }
    if (core::InterruptRequested()) {
      summary.interrupted = true;
      break;
    }
    std::vector<CubeView> views;
    for (int i = first; i < last; ++i) {
      CubeView view;
      GRASPOSE_CHECK_RUNTIME(MakeView(config, i, world, &view, &summary),
                             "cube view " << i << ": no reachable viewpoint in " << kAttemptsPerView
                                          << " attempts (the ranges lie beyond the arm's reach)");
      views.push_back(std::move(view));
      bar.Advance();
    }
    io::WriteFileAtomically(ShardPath(dir, shard), ShardBytes(views, config.image_px));
    summary.views_this_run += static_cast<int>(views.size());
  }
  bar.Finish();
  summary.views = 0;
  for (int shard = 0; shard < shards; ++shard) {
    if (fs::exists(ShardPath(dir, shard))) {
      summary.views +=
          std::min(config.views, (shard + 1) * config.shard_size) - shard * config.shard_size;
    }
  }
  summary.seconds = core::SecondsSince(start);
  if (summary.views == config.views) {
    io::WriteJsonFile(dir / kIndexFile, {{"views", config.views},
                                         {"shard_size", config.shard_size},
                                         {"image_px", config.image_px},
                                         {"last_run", ToJson(summary)}});
  }
  return summary;
}

std::vector<CubeView> ReadCubeViews(const fs::path& dir) {
  const nlohmann::json index = io::ReadJsonFile(dir / kIndexFile, "cube view index");
  io::JsonFields fields(index, (dir / kIndexFile).string());
  const int views = fields.Required<int>("views");
  const int shard_size = fields.Required<int>("shard_size");
  const int image_px = fields.Required<int>("image_px");
  std::vector<CubeView> all;
  for (int shard = 0; shard * shard_size < views; ++shard) {
    const fs::path path = ShardPath(dir, shard);
    GRASPOSE_CHECK_RUNTIME(fs::exists(path), "cube view set " << core::Quote(dir.string())
                                                              << " is missing "
                                                              << path.filename().string());
    std::vector<CubeView> part = ReadShard(path, image_px);
    for (CubeView& view : part) all.push_back(std::move(view));
  }
  GRASPOSE_CHECK_RUNTIME(static_cast<int>(all.size()) == views,
                         "cube view set " << core::Quote(dir.string()) << " holds " << all.size()
                                          << " views; its index says " << views);
  return all;
}

}  // namespace graspose::nbv
