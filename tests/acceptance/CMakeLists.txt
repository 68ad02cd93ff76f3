# Acceptance test: a dataset simulated by `retrotrack simulate` is checked by
# an independent checker written only from docs/FORMATS.md, in Python
# with numpy and OpenCV (Debian: python3-numpy python3-opencv).

# The Debian interpreter, where python3-numpy and python3-opencv install.
find_program(RETROTRACK_ACCEPTANCE_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT RETROTRACK_ACCEPTANCE_PYTHON)
  message(WARNING "acceptance: /usr/bin/python3 not found; "
                  "acceptance_simulated_dataset will fail")
  set(RETROTRACK_ACCEPTANCE_PYTHON /usr/bin/python3)
else()
  execute_process(COMMAND ${RETROTRACK_ACCEPTANCE_PYTHON} -c "import numpy, cv2"
                  RESULT_VARIABLE _retrotrack_py_rc OUTPUT_QUIET ERROR_QUIET)
  if(NOT _retrotrack_py_rc EQUAL 0)
    message(WARNING "acceptance: ${RETROTRACK_ACCEPTANCE_PYTHON} cannot import numpy and "
                    "cv2 (apt-get install python3-numpy python3-opencv); "
                    "acceptance_simulated_dataset will fail")
  endif()
endif()

find_program(RETROTRACK_BASH bash REQUIRED)

if(TARGET retrotrack)
  add_test(NAME acceptance_simulated_dataset
           COMMAND ${RETROTRACK_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/run_acceptance.sh
                   $<TARGET_FILE:retrotrack>
                   ${CMAKE_CURRENT_SOURCE_DIR}/check_dataset.py
                   ${CMAKE_BINARY_DIR}/acceptance_ds)
  set_tests_properties(acceptance_simulated_dataset PROPERTIES
    TIMEOUT 600
    LABELS acceptance
    ENVIRONMENT "RETROTRACK_PYTHON=${RETROTRACK_ACCEPTANCE_PYTHON}")
  # Naming on images rendered independently of `retrotrack simulate`
  # (render_views.py, written from the spec and the object files only).
  # NAMING_MIN_FRACTION (environment) is the least named fraction of the
  # visible targets with the network (issue 4's 97%); any wrong name fails.
  # Measured on 10 seeds of 60 scenes (2400 views): 97.6% with the network
  # (97.3-98.3% by seed), 96.0% without (94.5-97.6%), 0 wrong; on the 20
  # scenes run here 97.5% and 95.2%.
  # AprilTag tiles at the cell's distances (issue 17): the plate scenario of
  # render_views.py (four 40 mm tag36h11 tiles, tags of about 30 to 50 px,
  # tilts to 45 degrees, beside the cube). Measured on seed 1, 12 frames x 5
  # cameras: plate 100% named (98.3% with libapriltag on the whole image),
  # cube 97.5%, none wrong.
  add_test(NAME acceptance_apriltag_plate
           COMMAND ${RETROTRACK_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/run_plate_acceptance.sh
                   $<TARGET_FILE:retrotrack>
                   ${CMAKE_CURRENT_SOURCE_DIR}/render_views.py
                   ${CMAKE_CURRENT_SOURCE_DIR}/score_plate.py
                   ${CMAKE_BINARY_DIR}/acceptance_plate
                   --scenes 12)
  set_tests_properties(acceptance_apriltag_plate PROPERTIES
    TIMEOUT 600
    LABELS acceptance
    ENVIRONMENT "RETROTRACK_PYTHON=${RETROTRACK_ACCEPTANCE_PYTHON};PLATE_MIN_FRACTION=0.95;CUBE_MIN_FRACTION=0.97")
  add_test(NAME acceptance_independent_naming
           COMMAND ${RETROTRACK_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/run_naming_acceptance.sh
                   $<TARGET_FILE:retrotrack>
                   ${CMAKE_CURRENT_SOURCE_DIR}/render_views.py
                   ${CMAKE_CURRENT_SOURCE_DIR}/score_detections.py
                   ${CMAKE_BINARY_DIR}/acceptance_naming
                   --scenes 20)
  set_tests_properties(acceptance_independent_naming PROPERTIES
    TIMEOUT 600
    LABELS acceptance
    ENVIRONMENT "RETROTRACK_PYTHON=${RETROTRACK_ACCEPTANCE_PYTHON};NAMING_MIN_FRACTION=0.97;NAMING_MIN_FRACTION_NO_NETWORK=0.94")
  # Tracking on independent renders of a mixed five-camera rig with the true
  # network (issue 12): rows for every frame and object, at most 1% not ok,
  # overall error RMS <= 0.008 mm and 0.007 deg, RMS error / RMS sigma in
  # [0.6, 1.6]; from a detections log, the same pose log byte for byte.
  # Measured on 60 scenes (seed 1): 0.0070 mm, 0.0061 deg, ratios 1.13 and
  # 1.19, every row ok.
  add_test(NAME acceptance_independent_tracking
           COMMAND ${RETROTRACK_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/run_tracking_acceptance.sh
                   $<TARGET_FILE:retrotrack>
                   ${CMAKE_CURRENT_SOURCE_DIR}/render_views.py
                   ${CMAKE_CURRENT_SOURCE_DIR}/score_poses.py
                   ${CMAKE_BINARY_DIR}/acceptance_tracking
                   --scenes 20)
  set_tests_properties(acceptance_independent_tracking PROPERTIES
    TIMEOUT 600
    LABELS acceptance
    ENVIRONMENT "RETROTRACK_PYTHON=${RETROTRACK_ACCEPTANCE_PYTHON}")
  # Network calibration on independent renders (issue 13): the cube alone
  # through a 1.2 x 1.2 x 0.7 m volume, five cameras of two sensor sizes,
  # barrel and pincushion lenses; `retrotrack calibrate` from the images and
  # the cube file alone, scored by score_network.py against the true network
  # (after a rigid alignment <= 0.015 mm RMS, |scale| <= 20 ppm, distances
  # <= 0.015 mm RMS). 40 frames here (the issue's figures are for 60) to keep
  # the test, rendering included, near 3 minutes on 2 shared cores (160 s of
  # CPU: rendering 130 s, calibrate 25 s); the render is cached in
  # acceptance_calibration/ (render.stamp). Measured (seed 1):
  # 40 frames 0.0046 mm, +3.0 ppm, distances 0.0052 mm; 60 frames 0.0037 mm,
  # +3.2 ppm, 0.0042 mm.
  add_test(NAME acceptance_independent_calibration
           COMMAND ${RETROTRACK_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/run_calibration_acceptance.sh
                   $<TARGET_FILE:retrotrack>
                   ${CMAKE_CURRENT_SOURCE_DIR}/render_views.py
                   ${CMAKE_CURRENT_SOURCE_DIR}/score_network.py
                   ${CMAKE_BINARY_DIR}/acceptance_calibration
                   --scenes 40)
  set_tests_properties(acceptance_independent_calibration PROPERTIES
    TIMEOUT 1200
    LABELS acceptance
    RESOURCE_LOCK acceptance_calibration_render
    ENVIRONMENT "RETROTRACK_PYTHON=${RETROTRACK_ACCEPTANCE_PYTHON}")
  # The same with hard lenses and an imperfect cube (run_calibration_acceptance.sh
  # --hard: 12-coefficient lenses that a 5-coefficient model fits only to
  # 0.006-0.12 px RMS, the rendered targets N(0, 0.02 mm) off the cube file
  # that calibrate is given): the issue's shape figure, after a similarity
  # alignment <= 0.015 mm RMS. Measured with the 5-coefficient model (seed 1):
  # 60 frames 0.0062 mm (rigid 0.0062 mm, -0.1 ppm, distances 0.0062 mm);
  # 40 frames (run here) 0.0069 mm (0.0071 mm, -2.5 ppm, 0.0069 mm); it should
  # improve with the 8/12/14-coefficient models.
  add_test(NAME acceptance_independent_calibration_hard
           COMMAND ${RETROTRACK_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/run_calibration_acceptance.sh
                   $<TARGET_FILE:retrotrack>
                   ${CMAKE_CURRENT_SOURCE_DIR}/render_views.py
                   ${CMAKE_CURRENT_SOURCE_DIR}/score_network.py
                   ${CMAKE_BINARY_DIR}/acceptance_calibration_hard
                   --scenes 40 --hard)
  set_tests_properties(acceptance_independent_calibration_hard PROPERTIES
    TIMEOUT 1200
    LABELS acceptance
    ENVIRONMENT "RETROTRACK_PYTHON=${RETROTRACK_ACCEPTANCE_PYTHON}")
  # `retrotrack run` on independent renders (issue 14): a calibration run and
  # a probing run of one five-camera cell (render_views.py --scenario
  # calibration, the same 40 frames as acceptance_independent_calibration,
  # whose cached render in acceptance_calibration/ it shares, hence the
  # resource lock; and --scenario probing, the artefact's true tip 2-5 mm off
  # its file's nominal); `retrotrack calibrate` from the calibration images
  # and the cube file, then `retrotrack run` on the probing images with that
  # network, scored by score_tcp.py: |TCP - truth| <= 0.03 mm (the issue's
  # figure; goal 0.01), every frame with a row for every object, tcp.json as
  # spec section 8, and report.html rendered by headless Chromium without a
  # console message and stating the TCP; again with node2's images of a
  # quarter of the frames deleted. 64 probing frames (2 positions x 2 repeats
  # x 8 directions x 2 frames) x 5 cameras. Measured (seed 1): |TCP - truth|
  # 0.0022 mm, 0.0027 mm with node2 missing; seeds 2 and 3 0.0072 and 0.0133
  # mm. 236 s on 2 shared cores with nothing cached (rendering 64 + 101 s,
  # calibrate 17 s, each run 23 s), about 70 s less when the calibration
  # test's render is there.
  find_program(RETROTRACK_CHROMIUM NAMES chromium chromium-browser)
  if(NOT RETROTRACK_CHROMIUM)
    message(WARNING "acceptance: chromium not found (apt-get install chromium); "
                    "acceptance_independent_run will fail")
    set(RETROTRACK_CHROMIUM chromium)
  endif()
  add_test(NAME acceptance_independent_run
           COMMAND ${RETROTRACK_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/run_run_acceptance.sh
                   $<TARGET_FILE:retrotrack>
                   ${CMAKE_CURRENT_SOURCE_DIR}/render_views.py
                   ${CMAKE_CURRENT_SOURCE_DIR}/score_tcp.py
                   ${CMAKE_BINARY_DIR}/acceptance_run
                   --calibration-dir ${CMAKE_BINARY_DIR}/acceptance_calibration)
  set_tests_properties(acceptance_independent_run PROPERTIES
    TIMEOUT 900
    LABELS acceptance
    RESOURCE_LOCK acceptance_calibration_render
    ENVIRONMENT "RETROTRACK_PYTHON=${RETROTRACK_ACCEPTANCE_PYTHON};RETROTRACK_CHROMIUM=${RETROTRACK_CHROMIUM}")
else()
  message(STATUS "acceptance: no retrotrack target (apps/), "
                 "acceptance tests not added")
endif()
