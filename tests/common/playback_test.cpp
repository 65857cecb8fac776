// Placeholder until implemented.
#include <catch2/catch.hpp>
