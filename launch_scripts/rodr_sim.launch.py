"""ros2 launch file: the simulated arm and the RODR controller in lockstep, for a ROS 2 install.

    ros2 launch launch_scripts/rodr_sim.launch.py scenario:=paper-sim1

The binaries are taken from target/release of this workspace (no colcon package needed); both
nodes read the scenario's params file (launch_scripts/params/<scenario>.yaml). Record with
`ros2 bag record -s mcap /joint_states /motor_voltages /rodr_controller/reference /clock` or
`target/release/rodr-bag record -o run.mcap`.
"""
import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.actions import ExecuteProcess
from launch.substitutions import LaunchConfiguration
from launch.substitutions import PathJoinSubstitution

HERE = os.path.dirname(os.path.abspath(__file__))
BIN = os.path.join(os.path.dirname(HERE), "target", "release")


def generate_launch_description():
    scenario = LaunchConfiguration("scenario")
    params = PathJoinSubstitution([HERE, "params", [scenario, ".yaml"]])
    node = lambda name: ExecuteProcess(  # noqa: E731
        cmd=[os.path.join(BIN, name), "--ros-args", "--params-file", params],
        name=name,
        output="screen",
    )
    return LaunchDescription([
        DeclareLaunchArgument("scenario", default_value="paper-sim1",
                              description="paper-sim1, paper-sim2 or paper-sim3"),
        node("rodr_controller"),
        node("arm_plant_sim"),
    ])
