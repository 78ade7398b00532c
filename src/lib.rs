//! affkp: affordance keypoints for robot manipulation.
