# Tests of facework::hmm. The SPTK comparisons skip with a message when SPTK's
# tools are not installed (Debian package sptk, /usr/libexec/sptk/bin).
facework_add_test(hmm delta_windows DEPS facework::hmm)
facework_add_test(hmm mlpg DEPS facework::hmm LABELS sptk)
facework_add_test(hmm htk_param_io DEPS facework::hmm)
facework_add_test(hmm htk_mmf_io DEPS facework::hmm)
facework_add_test(hmm hmm_binary_io DEPS facework::hmm)
facework_add_test(hmm training_data DEPS facework::hmm)
facework_add_test(hmm hmm_training DEPS facework::hmm)
facework_add_test(hmm decision_tree DEPS facework::hmm)
facework_add_test(hmm alignment DEPS facework::hmm)
facework_add_test(hmm synthesis DEPS facework::hmm)
facework_add_test(hmm phasing_model DEPS facework::hmm)
facework_add_test(hmm global_variance DEPS facework::hmm)
