facework_add_test(fitting candide_model DEPS facework::fitting)
facework_add_test(fitting head_pose DEPS facework::fitting)
facework_add_test(fitting guided_pca DEPS facework::fitting)
