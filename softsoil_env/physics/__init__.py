"""The physics: the soil-tire model, the soil memory, the compiled contact substep, the pymunk
vehicle and its stacked storage, and one vehicle on one course (:mod:`.simulation`).

Nothing here knows about Gymnasium or the task."""
