#pragma once
// Private: PCD and PLY point clouds through PCL (all PCL includes stay in pcl_io.cpp).
#include <filesystem>

#include "lisar/lidar/point_cloud.hpp"

namespace lisar::pclio {

// x, y, z (required, finite), and when present: intensity, classification/label, return_number,
// number_of_returns, gps_time, rgb/rgba or red/green/blue; any other one-value field becomes an
// ExtraDimension (float64). A NaN/Inf coordinate is a lisar::Error naming the point index.
PointCloud readPcd(const std::filesystem::path& path);
PointCloud readPly(const std::filesystem::path& path);

// Counts of the header checked against the file's size before PCL allocates from them
// (pcl_header_check.cpp); throw lisar::Error naming the file and the field.
void checkPcdHeader(const std::filesystem::path& path);
void checkPlyHeader(const std::filesystem::path& path);

// x y z as float64, intensity (uint16), classification (uint8), red/green/blue (uint8), gps_time
// and return fields when the cloud has them; binary, written atomically.
void writePcd(const std::filesystem::path& path, const PointCloud& cloud);
void writePly(const std::filesystem::path& path, const PointCloud& cloud);

}  // namespace lisar::pclio
