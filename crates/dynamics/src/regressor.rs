//! Linear-in-parameters regressor (2.24). (Being written.)
