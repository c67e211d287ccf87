# Trajectory HMMs: dynamic features, parameter generation, HTK file formats,
# the model set and its training.
facework_add_library(hmm
  SOURCES
    alignment.cc
    decision_tree.cc
    decision_tree_io.cc
    delta_windows.cc
    forward_backward.cc
    global_variance.cc
    hmm_binary_io.cc
    hmm_model.cc
    hmm_statistics.cc
    hmm_training.cc
    htk_mmf_io.cc
    htk_param_io.cc
    mlpg.cc
    phasing_model.cc
    phasing_training.cc
    phone_questions.cc
    synthesis.cc
    training_data.cc
  PUBLIC_DEPS
    facework::core
    facework::segmentation
)
