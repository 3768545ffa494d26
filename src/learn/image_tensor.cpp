#include "graspose/learn/image_tensor.h"

#include <cstdint>
#include <cstring>

#include "graspose/core/error.h"

namespace graspose::learn {

torch::Tensor ImagesToTensor(const std::vector<cv::Mat>& images_bgr, const c10::Device& device) {
  GRASPOSE_CHECK_ARG(!images_bgr.empty(), "ImagesToTensor: no images");
  const cv::Size size = images_bgr.front().size();
  const int64_t batch = static_cast<int64_t>(images_bgr.size());
  torch::Tensor out = torch::empty({batch, size.height, size.width, 3}, torch::kUInt8);
  uint8_t* data = out.data_ptr<uint8_t>();
  const size_t bytes = static_cast<size_t>(size.area()) * 3;
  for (size_t i = 0; i < images_bgr.size(); ++i) {
    const cv::Mat& image = images_bgr[i];
    GRASPOSE_CHECK_ARG(image.type() == CV_8UC3 && image.size() == size,
                       "ImagesToTensor: image " << i << " is " << image.cols << " x " << image.rows
                                                << " of type " << image.type()
                                                << ", expected CV_8UC3 " << size.width << " x "
                                                << size.height);
    cv::Mat continuous = image.isContinuous() ? image : image.clone();
    std::memcpy(data + i * bytes, continuous.data, bytes);
  }
  // BGR -> RGB, HWC -> CHW, normalise.
  torch::Tensor rgb = out.flip({3}).permute({0, 3, 1, 2}).to(device).to(torch::kFloat32);
  return (rgb / 255.0 - 0.5) / 0.25;
}

}  // namespace graspose::learn
