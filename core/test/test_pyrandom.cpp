#include <gtest/gtest.h>

#include "mrtb/core/format.hpp"
#include "mrtb/core/pyrandom.hpp"

using mrtb::PyRandom;

TEST(PyRandom, RawOutputsOfSeedZeroMatchCPython) {
  PyRandom r(0);
  EXPECT_EQ(r.genrand_uint32(), 3626764237u);
  EXPECT_EQ(r.genrand_uint32(), 1654615998u);
  EXPECT_EQ(r.genrand_uint32(), 3255389356u);
}

TEST(PyRandom, RandomMatchesCPythonVectors) {
  PyRandom r0(0);
  EXPECT_EQ(r0.random(), 0.8444218515250481);
  EXPECT_EQ(r0.random(), 0.7579544029403025);
  EXPECT_EQ(r0.random(), 0.420571580830845);
  PyRandom r1(1);
  EXPECT_EQ(r1.random(), 0.13436424411240122);
  EXPECT_EQ(r1.random(), 0.8474337369372327);
  EXPECT_EQ(r1.random(), 0.763774618976614);
}

TEST(PyRandom, UniformThenExpovariateMatchCPython) {
  PyRandom r(7);
  EXPECT_EQ(r.uniform(-0.1, 0.1), -0.03523344703336753);
  EXPECT_EQ(r.expovariate(1.0), 0.16351845700547815);
}

TEST(PyRandom, SampleOfRange100MatchesCPython) {
  PyRandom r(0);
  EXPECT_EQ(r.sample_indices(100, 5), (std::vector<int>{49, 97, 53, 5, 33}));
}

TEST(PyRandom, SamplePoolMethodGivesDistinctIndices) {
  PyRandom r(3);
  auto v = r.sample_indices(10, 10);  // n <= setsize: pool method
  std::sort(v.begin(), v.end());
  for (int i = 0; i < 10; ++i) EXPECT_EQ(v[size_t(i)], i);
}

TEST(PyRandom, ReseedingRestartsTheStream) {
  PyRandom a(42), b(42);
  for (int i = 0; i < 1000; ++i) a.random();
  a.seed_int(42);
  EXPECT_EQ(a.random(), b.random());
}

TEST(PyRepr, MatchesPythonFloatRepr) {
  EXPECT_EQ(mrtb::py_repr(0.1 + 0.2), "0.30000000000000004");
  EXPECT_EQ(mrtb::py_repr(38.9081900955928), "38.9081900955928");
  EXPECT_EQ(mrtb::py_repr(1.0), "1.0");
  EXPECT_EQ(mrtb::py_repr(100.0), "100.0");
  EXPECT_EQ(mrtb::py_repr(0.25), "0.25");
  EXPECT_EQ(mrtb::py_repr(0.0001), "0.0001");
  EXPECT_EQ(mrtb::py_repr(1e-05), "1e-05");
  EXPECT_EQ(mrtb::py_repr(1e16), "1e+16");
  EXPECT_EQ(mrtb::py_repr(-1e18), "-1e+18");
  EXPECT_EQ(mrtb::py_repr(123456789.125), "123456789.125");
  EXPECT_EQ(mrtb::py_repr(0.0), "0.0");
}
