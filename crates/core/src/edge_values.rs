//! Input components for the bit-identity tests of restructured steps (tests only): signed
//! zeros, ordinary values, the epsilon floors' region, subnormals, squares that overflow or
//! underflow, the extremes, NaN and the infinities.

pub(crate) const EDGE_VALUES: [f64; 25] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    -3.0,
    0.3,
    -1.7,
    2.0,
    -0.25,
    2.5e-4,
    1e-3,
    -7e-4,
    5e-324,
    -2.2e-308,
    1e-160,
    1e154,
    -1e154,
    -1e300,
    1.3e308,
    f64::MAX,
    -f64::MAX,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
];
