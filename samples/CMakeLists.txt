include(EmbedFiles)
facework_embed_files(${CMAKE_CURRENT_BINARY_DIR}/embedded_data.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/data/canonical_face_model.obj
  ${CMAKE_CURRENT_SOURCE_DIR}/data/french_speaker.json
  ${CMAKE_CURRENT_SOURCE_DIR}/data/phasing.json
)

find_package(PkgConfig REQUIRED)
pkg_check_modules(ESPEAK_NG REQUIRED IMPORTED_TARGET espeak-ng)

facework_add_library(samples
  SOURCES
    ${CMAKE_CURRENT_BINARY_DIR}/embedded_data.cc
    audio_synth.cc
    bead_layout.cc
    board_footage.cc
    camera_rig.cc
    corpus_generator.cc
    espeak_voice.cc
    face_params.cc
    head_motion.cc
    lag_model.cc
    renderer.cc
    session_generator.cc
    speaker_model.cc
    truth_writer.cc
    utterance_script.cc
    virtual_face.cc
    virtual_speaker.cc
  PUBLIC_DEPS
    facework::fitting
    opencv_core
    opencv_imgproc
    opencv_imgcodecs
    opencv_videoio
  PRIVATE_DEPS
    PkgConfig::ESPEAK_NG
)
