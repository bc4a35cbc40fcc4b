"""Training: data sets made through the live pipeline on the synthetic operator
(`crops`, `arm_gesture_data`, `assembly_data`, and `hand_pixels` from real recordings
too; `real_crops`: a user's recordings as posture folders), the default models (`defaults`: shipped,
cached, or trained on first use) and the numba warm-up (`warm_kernels`).
"""

from perception.training.crops import CropSample, tracked_crops
from perception.training.defaults import (
    DEFAULT_MODELS,
    cache_dir,
    default_assembly_model,
    default_candidate_model,
    default_centre_model,
    default_five_state_model,
    default_hand_pixel_model,
    default_posture_model,
    warm,
)

__all__ = ["DEFAULT_MODELS", "CropSample", "cache_dir", "default_assembly_model", "default_candidate_model",
           "default_centre_model", "default_five_state_model", "default_hand_pixel_model",
           "default_posture_model", "tracked_crops",
           "warm"]
