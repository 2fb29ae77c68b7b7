//! Numerical inverse kinematics (thesis Algorithm 1). (Being written.)
