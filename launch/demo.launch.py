"""Launch the simulated arm, the posture controller, the simulated person and the recorder.

    ros2 launch lwa4_posture_control demo.launch.py [mode:=realtime|lockstep]
        [objective:=minimize_force|maximize_force|minimize_effective_mass|none]
        [duration:=0.0] [record:=true] [bag:=lwa4_demo_bag] [live:=none|bridge|server]
        [robot:=lwa4d|panda|ur5|/path/to/robot.yaml]

live:=bridge adds robot_state_publisher (/tf from /joint_states) and foxglove_bridge on
127.0.0.1:8765; live:=server adds this package's foxglove_server instead (the PyPI path's
viewer). Either way open ws://127.0.0.1:8765 in Foxglove with config/foxglove_layout.json.

Parameters come from the package's config/*.yaml, then the robot's (robot:=NAME|FILE, default
lwa4d: config/robots/<name>.yaml's joints, rest posture, scene and gains,
``RobotDescription.node_parameters``; docs/robots.md); the launch arguments override them.
(`lwa4 demo` starts the same executables as processes where `ros2 launch` is unavailable.)
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.conditions import IfCondition, LaunchConfigurationEquals
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = 'lwa4_posture_control'


def _config(name):
    return os.path.join(get_package_share_directory(PACKAGE), 'config', name)


def _robot(context):
    """The robot:= argument's description (config/robots/<name>.yaml or a file)."""
    from lwa4_posture_control.core.robot.description import load_robot
    return load_robot(LaunchConfiguration('robot').perform(context))


def _robot_nodes(context):
    """The nodes whose parameters and model follow the robot (resolved at launch time)."""
    mode = LaunchConfiguration('mode')
    objective = LaunchConfiguration('objective')
    duration = LaunchConfiguration('duration')
    robot = _robot(context)

    def params(node):
        return robot.node_parameters(node)

    sim_arm = Node(
        package=PACKAGE, executable='sim_arm', name='sim_arm', output='screen',
        parameters=[_config('sim_arm.yaml'), params('sim_arm'),
                    {'mode': mode, 'duration': duration}])
    controller = Node(
        package=PACKAGE, executable='posture_controller', name='posture_controller',
        output='screen',
        parameters=[_config('posture_controller.yaml'), params('posture_controller'),
                    {'objective': objective}])
    human = Node(
        package=PACKAGE, executable='human_publisher', name='human_publisher', output='screen',
        parameters=[_config('human_publisher.yaml'), params('human_publisher')])
    # the live view, ROS install: the standard nodes; PyPI-style: our foxglove_server
    state_publisher = Node(
        package='robot_state_publisher', executable='robot_state_publisher',
        name='robot_state_publisher', output='screen',
        parameters=[{'robot_description': robot.annotated_urdf()}],
        condition=LaunchConfigurationEquals('live', 'bridge'))
    live_server = Node(
        package=PACKAGE, executable='foxglove_server', name='foxglove_server', output='screen',
        parameters=[_config('foxglove_server.yaml'), params('foxglove_server')],
        condition=LaunchConfigurationEquals('live', 'server'))
    return [state_publisher, live_server, human, controller, sim_arm,
            # The run ends when the simulation does (duration > 0): stop everything else.
            RegisterEventHandler(OnProcessExit(
                target_action=sim_arm,
                on_exit=[EmitEvent(event=Shutdown(reason='sim_arm exited'))]))]


def generate_launch_description():
    record = LaunchConfiguration('record')
    bag = LaunchConfiguration('bag')
    recorder = Node(
        package=PACKAGE, executable='recorder', name='recorder', output='screen',
        parameters=[_config('recorder.yaml'), {'output': bag}],
        condition=IfCondition(record))
    bridge = Node(
        package='foxglove_bridge', executable='foxglove_bridge', name='foxglove_bridge',
        output='screen', parameters=[{'address': '127.0.0.1', 'port': 8765}],
        condition=LaunchConfigurationEquals('live', 'bridge'))

    return LaunchDescription([
        DeclareLaunchArgument('mode', default_value='realtime',
                              description='sim_arm mode: realtime | lockstep'),
        DeclareLaunchArgument('objective', default_value='minimize_force',
                              description='minimize_force | maximize_force | '
                                          'minimize_effective_mass | none'),
        DeclareLaunchArgument('duration', default_value='0.0',
                              description='simulated seconds before sim_arm exits (0 = forever)'),
        DeclareLaunchArgument('record', default_value='true',
                              description='start the recorder (rosbag2 MCAP)'),
        DeclareLaunchArgument('bag', default_value='lwa4_demo_bag',
                              description='bag directory the recorder writes'),
        DeclareLaunchArgument('live', default_value='none',
                              description='live view: none | bridge (robot_state_publisher + '
                                          'foxglove_bridge) | server (foxglove_server)'),
        DeclareLaunchArgument('robot', default_value='lwa4d',
                              description='the arm: lwa4d | panda | ur5 (config/robots/) or a '
                                          'robot description file'),
        bridge,
        recorder,
        OpaqueFunction(function=_robot_nodes),
    ])
