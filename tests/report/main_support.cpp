// The shared test helpers (temp dirs, real-data path), defined once for this suite.
#include "test_support_impl.hpp"
