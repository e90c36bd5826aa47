#include "planner/types.hpp"
