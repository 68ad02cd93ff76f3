#include "bench/opencv_peers.h"

#include <algorithm>
#include <cmath>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

namespace retrotrack {

namespace {

// Median and MAD-sigma from a sparse sample (every 7th pixel).
void BackgroundAndNoise(const cv::Mat& image, double* median, double* sigma) {
  std::vector<int> s;
  const int n = static_cast<int>(image.total());
  s.reserve(n / 7 + 1);
  for (int i = 0; i < n; i += 7) {
    s.push_back(image.depth() == CV_8U
                    ? image.data[i]
                    : reinterpret_cast<const uint16_t*>(image.data)[i]);
  }
  std::nth_element(s.begin(), s.begin() + s.size() / 2, s.end());
  *median = s[s.size() / 2];
  for (int& v : s) v = std::abs(v - static_cast<int>(*median));
  std::nth_element(s.begin(), s.begin() + s.size() / 2, s.end());
  *sigma = std::max(1.0, 1.4826 * s[s.size() / 2]);
}

}  // namespace

std::vector<Eigen::Vector2d> OpenCVThresholdCentroids(const cv::Mat& image) {
  double median, sigma;
  BackgroundAndNoise(image, &median, &sigma);
  const double scale = image.depth() == CV_8U ? 1.0 : 256.0;
  const double level = median + std::max(6 * sigma, 5 * scale);
  cv::Mat binary;
  cv::threshold(image, binary, level, 255, cv::THRESH_BINARY);
  if (binary.depth() != CV_8U) binary.convertTo(binary, CV_8U);
  cv::Mat labels, stats, centroids;
  const int n =
      cv::connectedComponentsWithStats(binary, labels, stats, centroids, 8, CV_32S);
  std::vector<Eigen::Vector2d> out;
  for (int i = 1; i < n; ++i) {
    const int x0 = std::max(0, stats.at<int>(i, cv::CC_STAT_LEFT) - 2);
    const int y0 = std::max(0, stats.at<int>(i, cv::CC_STAT_TOP) - 2);
    const int x1 =
        std::min(image.cols - 1, stats.at<int>(i, cv::CC_STAT_LEFT) +
                                     stats.at<int>(i, cv::CC_STAT_WIDTH) + 1);
    const int y1 =
        std::min(image.rows - 1, stats.at<int>(i, cv::CC_STAT_TOP) +
                                     stats.at<int>(i, cv::CC_STAT_HEIGHT) + 1);
    double sw = 0, su = 0, sv = 0;
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const double value =
            image.depth() == CV_8U ? image.at<uint8_t>(y, x) : image.at<uint16_t>(y, x);
        const double w = std::max(0.0, value - median);
        sw += w;
        su += w * x;
        sv += w * y;
      }
    }
    if (sw > 0) out.emplace_back(su / sw, sv / sw);
  }
  return out;
}

std::vector<Eigen::Vector2d> OpenCVSimpleBlobs(const cv::Mat& image) {
  // SimpleBlobDetector wants 8 bits: a 16-bit image is scaled down to them,
  // so the thresholds are in 8-bit DN for both.
  cv::SimpleBlobDetector::Params p;
  p.blobColor = 255;
  p.minThreshold = 20;
  p.maxThreshold = 200;
  p.thresholdStep = 10;
  p.filterByArea = true;
  p.minArea = 4;
  p.maxArea = 5000;
  p.filterByCircularity = false;
  p.filterByConvexity = false;
  p.filterByInertia = false;
  p.filterByColor = true;
  const cv::Ptr<cv::SimpleBlobDetector> detector = cv::SimpleBlobDetector::create(p);
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat input = image;
  if (image.depth() != CV_8U) image.convertTo(input, CV_8U, 1.0 / 256);
  detector->detect(input, keypoints);
  std::vector<Eigen::Vector2d> out;
  for (const auto& k : keypoints) out.emplace_back(k.pt.x, k.pt.y);
  return out;
}

}  // namespace retrotrack
