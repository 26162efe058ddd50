# planner F: planner E (spaces apart, the library's names trained as text) with half the round-1 conversations recoloured
tokenizer_spaces: apart
object_library_text_loss: names
plan_recolour: 0.5
