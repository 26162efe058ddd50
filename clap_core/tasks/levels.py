"""GemBench's variation ids per level (docs/benchmark.md), as data."""

TRAIN = (
    "push_button+0", "push_button+3", "push_button+4",
    "pick_and_lift+0", "pick_and_lift+2", "pick_and_lift+7",
    "pick_up_cup+8", "pick_up_cup+9", "pick_up_cup+11",
    "slide_block_to_color_target+0", "slide_block_to_color_target+1",
    "reach_and_drag+14", "reach_and_drag+18",
    "close_jar+15", "close_jar+16",
    "light_bulb_in+17", "light_bulb_in+19",
    "close_fridge+0", "close_laptop_lid+0", "close_microwave+0", "open_door+0", "open_box+0",
    "open_drawer+0", "open_drawer+2",
    "stack_blocks+30", "stack_blocks+36", "stack_blocks+39",
    "put_groceries_in_cupboard+0", "put_groceries_in_cupboard+3",
    "put_money_in_safe+0", "put_money_in_safe+1",
)

L2 = (
    "push_button+13", "push_button+15", "push_button+17",
    "pick_and_lift+14", "pick_and_lift+16", "pick_and_lift+18",
    "pick_up_cup+10", "pick_up_cup+12", "pick_up_cup+13",
    "stack_blocks+24", "stack_blocks+27", "stack_blocks+33",
    "slide_block_to_color_target+2", "slide_block_to_color_target+3",
    "reach_and_drag+5", "reach_and_drag+7",
    "close_jar+3", "close_jar+4",
    "light_bulb_in+1", "light_bulb_in+2",
    "put_groceries_in_cupboard+7", "put_groceries_in_cupboard+8",
    "put_cube_in_safe+0", "lamp_on+0",
    "pick_and_lift_cylinder+0", "pick_and_lift_star+0", "pick_and_lift_moon+0", "pick_and_lift_toy+0",
)

L3 = (
    "close_fridge2+0", "close_laptop_lid2+0", "close_microwave2+0", "open_door2+0", "open_box2+0",
    "open_drawer2+0", "open_drawer3+0",
    "open_drawer_long+0", "open_drawer_long+1", "open_drawer_long+2", "open_drawer_long+3",
    "toilet_seat_up+0", "close_grill+0",
    "close_door+0", "close_box+0", "close_drawer+0", "open_fridge+0", "open_laptop_lid+0", "open_microwave+0",
    "open_drawer+1", "put_money_in_safe+2",
)

L4 = (
    "push_buttons4+1", "push_buttons4+2", "push_buttons4+3",
    "tower4+1", "tower4+3",
    "stack_cups+0", "stack_cups+3",
    "put_items_in_drawer+0", "put_items_in_drawer+2", "put_items_in_drawer+4",
    "take_shoes_out_of_box+0",
    "put_all_groceries_in_cupboard+0",
)

LEVELS = {"train": TRAIN, "l1": TRAIN, "l2": L2, "l3": L3, "l4": L4}
