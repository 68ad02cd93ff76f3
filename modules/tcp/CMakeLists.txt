# Boost.Math (header-only): the normal and chi-square quantiles of
# robust_stats.cc; not in any public header, so linked privately.
find_package(Boost 1.74 REQUIRED)

retrotrack_add_library(retrotrack_tcp
  SRCS
    contact_frames.cc
    contact_method.cc
    contact_model.cc
    fit_common.cc
    paper_and_lsq_methods.cc
    pivot_fit.cc
    robust_stats.cc
    sphere_fit.cc
    tcp_calibration.cc
    tcp_from_pose_log.cc
    tcp_report_json.cc
    tcp_summary.cc
    tracking_noise.cc
  DEPS
    retrotrack_core
    Ceres::ceres
    Eigen3::Eigen
    nlohmann_json::nlohmann_json
)
target_link_libraries(retrotrack_tcp PRIVATE Boost::headers)
