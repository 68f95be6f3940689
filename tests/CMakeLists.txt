# One GoogleTest executable per module (tests/<module>/*.cpp) plus end-to-end tests that run the
# built `lisar` binary (tests/e2e). Real-data tests read LISAR_DATA and skip without it.
lisar_test_suite(core DEPS lisar::core)
lisar_test_suite(lidar DEPS lisar::lidar lisar::core)
lisar_test_suite(mesh DEPS lisar::mesh lisar::core)
lisar_test_suite(roughness DEPS lisar::roughness lisar::lidar lisar::core)
lisar_test_suite(simulate DEPS lisar::simulate lisar::mesh lisar::core)
lisar_test_suite(e2e DEPS lisar::lidar lisar::mesh lisar::core lisar_dep::json)
lisar_test_suite(pipeline DEPS lisar::pipeline lisar::lidar lisar::core)
lisar_test_suite(report DEPS lisar::report lisar::core)
