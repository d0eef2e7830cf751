# Encoders and plan sources. The non-learned ones use OpenCV only; libtorch models join later
# in their own target so that torch headers stay out of everything else.
add_library(tevir_model STATIC
  demo_plan_source.cc
  demonstration.cc
  image_encoder.cc
  paraphrases.cc
  rgb_image.cc
  word_tokenizer.cc)
target_link_libraries(tevir_model PUBLIC tevir_core opencv_core opencv_imgproc opencv_imgcodecs
  nlohmann_json::nlohmann_json)
target_include_directories(tevir_model SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
tevir_warnings(tevir_model)

# The learned models (libtorch). Torch headers stay inside these sources.
find_package(Torch REQUIRED)
add_library(tevir_torch_model STATIC bundle.cc compute_rate.cc fast_encoder.cc rnd.cc text_encoder.cc
  torch_images.cc torch_util.cc video_diffusion.cc vq_autoencoder.cc)
target_link_libraries(tevir_torch_model PUBLIC tevir_model PRIVATE ${TORCH_LIBRARIES})
tevir_warnings(tevir_torch_model)

# The training pipeline and evaluation (torch-free sources over the models above). It reads
# the datasets that tevir-sim collect writes, running tevir-sim as a child when it needs one.
add_library(tevir_train STATIC
  train/calibration.cc
  train/evaluation.cc
  train/expert_dataset.cc
  train/loss_plot.cc
  train/model_card.cc
  train/pipeline.cc
  train/projection_fit.cc)
target_link_libraries(tevir_train PUBLIC tevir_torch_model)
tevir_warnings(tevir_train)
