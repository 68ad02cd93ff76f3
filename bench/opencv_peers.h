// The peers the detector is measured against, built only from OpenCV: what a
// user would write with the library.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace retrotrack {

// Global threshold at median + 6 MAD-sigma (at least +5 8-bit DN), then
// cv::connectedComponentsWithStats and a grey-weighted centroid of
// background-subtracted values over each component's box grown by 2 px.
std::vector<Eigen::Vector2d> OpenCVThresholdCentroids(const cv::Mat& image);

// cv::SimpleBlobDetector: blobColor 255, thresholds 20 to 200 in steps of 10
// (8-bit DN; a 16-bit image is scaled down to 8 bits first), area filter only.
std::vector<Eigen::Vector2d> OpenCVSimpleBlobs(const cv::Mat& image);

}  // namespace retrotrack
