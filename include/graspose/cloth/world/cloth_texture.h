// The cloth's texture, as the thesis paints its cloths (3.3.2, Fig. 3.3): the base colour and
// pattern of the fabric, and a band of a distinct hem colour along the whole border, which
// colour segmentation turns into the physical-edge labels. The texture covers the cloth once
// (texture u along the width, v along the height); the band is hem_width_m wide on every side.
#pragma once

#include <opencv2/core.hpp>

#include "graspose/cloth/world/cloth_world.h"

namespace graspose::cloth {

/// The texture of `spec`, CV_8UC3 BGR, `pixels_per_m` texels per metre of cloth (at least 64
/// texels a side). Patterns: "plain"; "stripes" (5 cm stripes of the base colour and a
/// darker one across the width); "checker" (5 cm squares of the base colour and a lighter
/// one). Throws std::invalid_argument for an invalid spec or pixels_per_m outside [100, 5000].
cv::Mat ClothTexture(const ClothSpec& spec, double pixels_per_m = 600.0);

}  // namespace graspose::cloth
