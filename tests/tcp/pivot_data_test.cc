// The real pivot recording of testdata/pivot (scikit-surgerycore's
// PivotCalibration test data, 1151 poses). Their regression test
// (tests/algorithms/test_pivot.py, test_return_value, on all files of
// tests/data/PivotCalibration) expects for the plain linear least-squares
// pivot calibration of these 1151 poses:
//   tip offset (-14.476, 395.143, -7.558), pivot (-805.285, -85.448, -2112.066)
//   and a residual error (RMS of the 3n linear residuals) of 1.838 mm.
// (A later version of that test expects other figures, 394.634 for y, 1.761
// mm residual, ...; they belong to a changed file set, not to this one.)
#include <cmath>
#include <iostream>
#include <string>

#include <gtest/gtest.h>

#include "modules/core/pose_log.h"
#include "modules/tcp/contact_frames.h"
#include "modules/tcp/tcp_calibration.h"
#include "modules/tcp/tcp_report_json.h"

namespace retrotrack {
namespace {

// The recording, in the repository (testdata/pivot/README.md).
const std::string kPivotLog = RETROTRACK_SOURCE_DIR "/testdata/pivot/poses.csv";

const Eigen::Vector3d kPublishedTip(-14.476, 395.143, -7.558);
const Eigen::Vector3d kPublishedPivot(-805.285, -85.448, -2112.066);
constexpr double kPublishedResidual = 1.838;
constexpr double kFigureTolerance = 0.005;  // the figure, mm

class PivotData : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const std::vector<PoseRecord> log = ReadPoseLog(kPivotLog);
    const ContactFrameSet data =
        ExtractContactFrames(log, kPivotLog, "pointer", "", Eigen::Vector3d::Zero());
    TcpOptions options;
    options.method = "lsq";
    options.radius_mm = 0.0;
    options.bootstrap_samples = 100;
    report_ = new TcpCalibration(CalibrateTcp(data, options));
  }
  static void TearDownTestSuite() { delete report_; }
  static TcpCalibration* report_;
};

TcpCalibration* PivotData::report_ = nullptr;

TEST_F(PivotData, LeastSquaresMatchesPublishedExpectation) {
  const TcpCalibration& r = *report_;
  EXPECT_EQ(r.method, "lsq");
  ASSERT_TRUE(r.pivot_world_mm.has_value());
  std::cout.precision(7);
  std::cout << "lsq tip " << r.tcp_mm.transpose() << "  pivot "
            << r.pivot_world_mm->transpose() << "  rms_per_axis "
            << r.methods.at("lsq").rms_per_axis_mm.value() << "\n";
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(r.tcp_mm[k], kPublishedTip[k], kFigureTolerance) << "tip axis " << k;
    EXPECT_NEAR((*r.pivot_world_mm)[k], kPublishedPivot[k], kFigureTolerance)
        << "pivot axis " << k;
  }
  EXPECT_NEAR(r.methods.at("lsq").rms_per_axis_mm.value(), kPublishedResidual, 0.0005);
  EXPECT_EQ(r.methods.at("lsq").num_used_frames.value(), 1151);
}

TEST_F(PivotData, ContactRejectsFramesAndStaysNearLeastSquares) {
  const TcpMethodSolution& contact = report_->methods.at("contact");
  const TcpMethodSolution& lsq = report_->methods.at("lsq");
  std::cout << "contact tip " << contact.tcp_mm.transpose() << " pivot "
            << contact.pivot_world_mm->transpose() << " used "
            << *contact.num_used_frames << " rejected " << *contact.num_rejected_frames
            << " rms " << *contact.rms_mm << "\n"
            << ToTcpReport(*report_).methods.at("contact").extra["diagnostics"].dump()
            << "\n";
  EXPECT_GT(contact.num_rejected_frames.value(), 0);
  EXPECT_LT((contact.tcp_mm - lsq.tcp_mm).norm(), 3.0);
  EXPECT_TRUE(contact.sigma_mm.has_value());
  EXPECT_TRUE(report_->methods.count("paper1"));
}

}  // namespace
}  // namespace retrotrack
