# A warehouse run by four mobile robots: three aisles of racks (each rack with four
# shelf levels), charging docks, a conveyor and loading doors. Lengths in metres,
# angles in degrees. One frame per line, so the file stays easy to edit and to diff.
#
# Layout: x runs along the aisles, y across them, z up. Rack r of aisle A stands at
# x = 2 + 2.5 (r - 1) along its aisle; its levels are 0.1, 1.1, 2.1 and 3.1 m up.
#
# Worked by hand (tests/test_scene_examples.py): robot_2 stands at (12.5, 4.0), turned
# 180 degrees. Its fork is 0.7 ahead of it and 1.4 up, so in the warehouse the fork is
# at (12.5 - 0.7, 4.0, 1.4) = (11.8, 4.0, 1.4), turned 180 degrees about z.
frametree: 1
units: {angle: deg, length: m}

frames:
  warehouse:           {}
  floor:               {parent: warehouse}
  office:              {parent: warehouse, translation: [-4, 1, 0]}

  # --- aisle A ---
  aisle_a:             {parent: floor, translation: [0, 2, 0]}
  rack_a1:             {parent: aisle_a, translation: [2, -0.8, 0]}
  rack_a1_level_1:     {parent: rack_a1, translation: [0, 0, 0.1]}
  rack_a1_level_2:     {parent: rack_a1, translation: [0, 0, 1.1]}
  rack_a1_level_3:     {parent: rack_a1, translation: [0, 0, 2.1]}
  rack_a1_level_4:     {parent: rack_a1, translation: [0, 0, 3.1]}
  rack_a2:             {parent: aisle_a, translation: [4.5, -0.8, 0], rotation: {axis: [0, 0, 1], angle: 180}}
  rack_a2_level_1:     {parent: rack_a2, translation: [0, 0, 0.1]}
  rack_a2_level_2:     {parent: rack_a2, translation: [0, 0, 1.1]}
  rack_a2_level_3:     {parent: rack_a2, translation: [0, 0, 2.1]}
  rack_a2_level_4:     {parent: rack_a2, translation: [0, 0, 3.1]}
  rack_a3:             {parent: aisle_a, translation: [7, -0.8, 0]}
  rack_a3_level_1:     {parent: rack_a3, translation: [0, 0, 0.1]}
  rack_a3_level_2:     {parent: rack_a3, translation: [0, 0, 1.1]}
  rack_a3_level_3:     {parent: rack_a3, translation: [0, 0, 2.1]}
  rack_a3_level_4:     {parent: rack_a3, translation: [0, 0, 3.1]}
  rack_a4:             {parent: aisle_a, translation: [9.5, -0.8, 0], rotation: {axis: [0, 0, 1], angle: 180}}
  rack_a4_level_1:     {parent: rack_a4, translation: [0, 0, 0.1]}
  rack_a4_level_2:     {parent: rack_a4, translation: [0, 0, 1.1]}
  rack_a4_level_3:     {parent: rack_a4, translation: [0, 0, 2.1]}
  rack_a4_level_4:     {parent: rack_a4, translation: [0, 0, 3.1]}
  rack_a5:             {parent: aisle_a, translation: [12, -0.8, 0]}
  rack_a5_level_1:     {parent: rack_a5, translation: [0, 0, 0.1]}
  rack_a5_level_2:     {parent: rack_a5, translation: [0, 0, 1.1]}
  rack_a5_level_3:     {parent: rack_a5, translation: [0, 0, 2.1]}
  rack_a5_level_4:     {parent: rack_a5, translation: [0, 0, 3.1]}
  rack_a6:             {parent: aisle_a, translation: [14.5, -0.8, 0], rotation: {axis: [0, 0, 1], angle: 180}}
  rack_a6_level_1:     {parent: rack_a6, translation: [0, 0, 0.1]}
  rack_a6_level_2:     {parent: rack_a6, translation: [0, 0, 1.1]}
  rack_a6_level_3:     {parent: rack_a6, translation: [0, 0, 2.1]}
  rack_a6_level_4:     {parent: rack_a6, translation: [0, 0, 3.1]}
  # --- aisle B ---
  aisle_b:             {parent: floor, translation: [0, 6, 0]}
  rack_b1:             {parent: aisle_b, translation: [2, -0.8, 0]}
  rack_b1_level_1:     {parent: rack_b1, translation: [0, 0, 0.1]}
  rack_b1_level_2:     {parent: rack_b1, translation: [0, 0, 1.1]}
  rack_b1_level_3:     {parent: rack_b1, translation: [0, 0, 2.1]}
  rack_b1_level_4:     {parent: rack_b1, translation: [0, 0, 3.1]}
  rack_b2:             {parent: aisle_b, translation: [4.5, -0.8, 0], rotation: {axis: [0, 0, 1], angle: 180}}
  rack_b2_level_1:     {parent: rack_b2, translation: [0, 0, 0.1]}
  rack_b2_level_2:     {parent: rack_b2, translation: [0, 0, 1.1]}
  rack_b2_level_3:     {parent: rack_b2, translation: [0, 0, 2.1]}
  rack_b2_level_4:     {parent: rack_b2, translation: [0, 0, 3.1]}
  rack_b3:             {parent: aisle_b, translation: [7, -0.8, 0]}
  rack_b3_level_1:     {parent: rack_b3, translation: [0, 0, 0.1]}
  rack_b3_level_2:     {parent: rack_b3, translation: [0, 0, 1.1]}
  rack_b3_level_3:     {parent: rack_b3, translation: [0, 0, 2.1]}
  rack_b3_level_4:     {parent: rack_b3, translation: [0, 0, 3.1]}
  rack_b4:             {parent: aisle_b, translation: [9.5, -0.8, 0], rotation: {axis: [0, 0, 1], angle: 180}}
  rack_b4_level_1:     {parent: rack_b4, translation: [0, 0, 0.1]}
  rack_b4_level_2:     {parent: rack_b4, translation: [0, 0, 1.1]}
  rack_b4_level_3:     {parent: rack_b4, translation: [0, 0, 2.1]}
  rack_b4_level_4:     {parent: rack_b4, translation: [0, 0, 3.1]}
  rack_b5:             {parent: aisle_b, translation: [12, -0.8, 0]}
  rack_b5_level_1:     {parent: rack_b5, translation: [0, 0, 0.1]}
  rack_b5_level_2:     {parent: rack_b5, translation: [0, 0, 1.1]}
  rack_b5_level_3:     {parent: rack_b5, translation: [0, 0, 2.1]}
  rack_b5_level_4:     {parent: rack_b5, translation: [0, 0, 3.1]}
  rack_b6:             {parent: aisle_b, translation: [14.5, -0.8, 0], rotation: {axis: [0, 0, 1], angle: 180}}
  rack_b6_level_1:     {parent: rack_b6, translation: [0, 0, 0.1]}
  rack_b6_level_2:     {parent: rack_b6, translation: [0, 0, 1.1]}
  rack_b6_level_3:     {parent: rack_b6, translation: [0, 0, 2.1]}
  rack_b6_level_4:     {parent: rack_b6, translation: [0, 0, 3.1]}
  # --- aisle C ---
  aisle_c:             {parent: floor, translation: [0, 10, 0]}
  rack_c1:             {parent: aisle_c, translation: [2, -0.8, 0]}
  rack_c1_level_1:     {parent: rack_c1, translation: [0, 0, 0.1]}
  rack_c1_level_2:     {parent: rack_c1, translation: [0, 0, 1.1]}
  rack_c1_level_3:     {parent: rack_c1, translation: [0, 0, 2.1]}
  rack_c1_level_4:     {parent: rack_c1, translation: [0, 0, 3.1]}
  rack_c2:             {parent: aisle_c, translation: [4.5, -0.8, 0], rotation: {axis: [0, 0, 1], angle: 180}}
  rack_c2_level_1:     {parent: rack_c2, translation: [0, 0, 0.1]}
  rack_c2_level_2:     {parent: rack_c2, translation: [0, 0, 1.1]}
  rack_c2_level_3:     {parent: rack_c2, translation: [0, 0, 2.1]}
  rack_c2_level_4:     {parent: rack_c2, translation: [0, 0, 3.1]}
  rack_c3:             {parent: aisle_c, translation: [7, -0.8, 0]}
  rack_c3_level_1:     {parent: rack_c3, translation: [0, 0, 0.1]}
  rack_c3_level_2:     {parent: rack_c3, translation: [0, 0, 1.1]}
  rack_c3_level_3:     {parent: rack_c3, translation: [0, 0, 2.1]}
  rack_c3_level_4:     {parent: rack_c3, translation: [0, 0, 3.1]}
  rack_c4:             {parent: aisle_c, translation: [9.5, -0.8, 0], rotation: {axis: [0, 0, 1], angle: 180}}
  rack_c4_level_1:     {parent: rack_c4, translation: [0, 0, 0.1]}
  rack_c4_level_2:     {parent: rack_c4, translation: [0, 0, 1.1]}
  rack_c4_level_3:     {parent: rack_c4, translation: [0, 0, 2.1]}
  rack_c4_level_4:     {parent: rack_c4, translation: [0, 0, 3.1]}
  rack_c5:             {parent: aisle_c, translation: [12, -0.8, 0]}
  rack_c5_level_1:     {parent: rack_c5, translation: [0, 0, 0.1]}
  rack_c5_level_2:     {parent: rack_c5, translation: [0, 0, 1.1]}
  rack_c5_level_3:     {parent: rack_c5, translation: [0, 0, 2.1]}
  rack_c5_level_4:     {parent: rack_c5, translation: [0, 0, 3.1]}
  rack_c6:             {parent: aisle_c, translation: [14.5, -0.8, 0], rotation: {axis: [0, 0, 1], angle: 180}}
  rack_c6_level_1:     {parent: rack_c6, translation: [0, 0, 0.1]}
  rack_c6_level_2:     {parent: rack_c6, translation: [0, 0, 1.1]}
  rack_c6_level_3:     {parent: rack_c6, translation: [0, 0, 2.1]}
  rack_c6_level_4:     {parent: rack_c6, translation: [0, 0, 3.1]}

  # --- robots: a base, a lift with a fork, a lidar and a camera each ---
  robot_1:             {parent: floor, translation: [3, 0.8, 0]}
  robot_1/lift:        {parent: robot_1, translation: [0.4, 0, 0.2]}
  robot_1/fork:        {parent: robot_1/lift, translation: [0.3, 0, 1.2]}
  robot_1/lidar:       {parent: robot_1, translation: [0, 0, 0.5]}
  robot_1/camera:      {parent: robot_1, translation: [0.45, 0, 0.9], rotation: {rpy: [0, 20, 0]}}
  robot_2:             {parent: floor, translation: [12.5, 4, 0], rotation: {axis: [0, 0, 1], angle: 180}}
  robot_2/lift:        {parent: robot_2, translation: [0.4, 0, 0.2]}
  robot_2/fork:        {parent: robot_2/lift, translation: [0.3, 0, 1.2]}
  robot_2/lidar:       {parent: robot_2, translation: [0, 0, 0.5]}
  robot_2/camera:      {parent: robot_2, translation: [0.45, 0, 0.9], rotation: {rpy: [0, 20, 0]}}
  robot_3:             {parent: floor, translation: [7.25, 8.1, 0], rotation: {axis: [0, 0, 1], angle: 90}}
  robot_3/lift:        {parent: robot_3, translation: [0.4, 0, 0.2]}
  robot_3/fork:        {parent: robot_3/lift, translation: [0.3, 0, 1.2]}
  robot_3/lidar:       {parent: robot_3, translation: [0, 0, 0.5]}
  robot_3/camera:      {parent: robot_3, translation: [0.45, 0, 0.9], rotation: {rpy: [0, 20, 0]}}
  robot_4:             {parent: floor, translation: [15, 11.6, 0], rotation: {axis: [0, 0, 1], angle: -45}}
  robot_4/lift:        {parent: robot_4, translation: [0.4, 0, 0.2]}
  robot_4/fork:        {parent: robot_4/lift, translation: [0.3, 0, 1.2]}
  robot_4/lidar:       {parent: robot_4, translation: [0, 0, 0.5]}
  robot_4/camera:      {parent: robot_4, translation: [0.45, 0, 0.9], rotation: {rpy: [0, 20, 0]}}

  # --- charging docks along the west wall ---
  dock_1:              {parent: floor, translation: [-1, 2.5, 0], rotation: {axis: [0, 0, 1], angle: 90}}
  dock_2:              {parent: floor, translation: [-1, 5, 0], rotation: {axis: [0, 0, 1], angle: 90}}
  dock_3:              {parent: floor, translation: [-1, 7.5, 0], rotation: {axis: [0, 0, 1], angle: 90}}
  dock_4:              {parent: floor, translation: [-1, 10, 0], rotation: {axis: [0, 0, 1], angle: 90}}

  # --- conveyor and loading doors ---
  conveyor:            {parent: floor, translation: [20, 6, 0.9], rotation: {axis: [0, 0, 1], angle: 90}}
  conveyor/roller_1:   {parent: conveyor, translation: [-1, 0, 0]}
  conveyor/roller_2:   {parent: conveyor, translation: [0, 0, 0]}
  conveyor/roller_3:   {parent: conveyor, translation: [1, 0, 0]}
  conveyor/roller_4:   {parent: conveyor, translation: [2, 0, 0]}
  conveyor/roller_5:   {parent: conveyor, translation: [3, 0, 0]}
  door_1:              {parent: warehouse, translation: [22, 2, 0], metadata: {status: closed}}
  door_2:              {parent: warehouse, translation: [22, 6, 0], metadata: {status: closed}}
  door_3:              {parent: warehouse, translation: [22, 10, 0], metadata: {status: closed}}
