#include "test_support_impl.hpp"
