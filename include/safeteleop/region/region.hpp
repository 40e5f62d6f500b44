#pragma once
// Umbrella header of the region/ module (safe half-spaces from obstacles, Ch. 4-6). See docs/region.md.
#include "safeteleop/region/halfspace_set.hpp"
#include "safeteleop/region/obstacle_field.hpp"
#include "safeteleop/region/point_cloud.hpp"
#include "safeteleop/region/reach_region.hpp"
#include "safeteleop/region/svm_region.hpp"
