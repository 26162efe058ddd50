# planner E: the CPU preset with the tokenizer's spaces apart and the library's names trained as text
tokenizer_spaces: apart
object_library_text_loss: names
