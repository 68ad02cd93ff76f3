// The blurred edge of a disc's image: the normal cdf (and pdf) of the
// signed distance to the rim over the blur, from a table (the model fits
// evaluate it for every pixel of every target). Shared by the detector's
// optional model fit and the deblending of merged images.
#pragma once

#include "modules/core/normal_cdf_table.h"

namespace retrotrack {

using EdgeTables = NormalCdfTable<4096>;

inline const EdgeTables& Edges() {
  static const EdgeTables tables;
  return tables;
}

}  // namespace retrotrack
