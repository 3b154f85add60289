"""Programs over the physics that are not environments: torque profiles and the traced study of
one profile on a course, the accuracy study of the physics step, the robustness run and the
speed benchmark."""
