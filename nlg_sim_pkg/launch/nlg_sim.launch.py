"""ROS 2 launch file of the nlg-sim node graph (for a ROS 2 install; the venv uses nlg-demo).

    ros2 launch nlg_sim_pkg nlg_sim.launch.py clock_mode:=lockstep damper:=true record:=true

Starts speed_ramp, runway and gear_dynamics with share/nlg_sim_pkg/config/nodes.yaml (or
``params_file:=...``), plus shimmy_damper (``damper:=true``; in lockstep it is then in the loop)
and the recorder (``record:=true``). ``clock_mode`` realtime | fast | lockstep; in fast and
lockstep every other node runs with use_sim_time (the gear node owns /clock).
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node

PACKAGE = 'nlg_sim_pkg'


def generate_launch_description():
    share = get_package_share_directory(PACKAGE)
    params = LaunchConfiguration('params_file')
    clock = LaunchConfiguration('clock_mode')
    damper = LaunchConfiguration('damper')
    sim_time = PythonExpression(["'", clock, "' != 'realtime'"])
    in_loop = PythonExpression(["'", clock, "' == 'lockstep' and '", damper, "'.lower() == 'true'"])
    arguments = [
        DeclareLaunchArgument('params_file', default_value=os.path.join(share, 'config', 'nodes.yaml'),
                              description='node parameter YAML'),
        DeclareLaunchArgument('config_file', default_value='',
                              description='gear/runway parameter YAML (empty: shipped baseline.yaml)'),
        DeclareLaunchArgument('clock_mode', default_value='realtime', description='realtime | fast | lockstep'),
        DeclareLaunchArgument('torsion', default_value='free-play', description='linear | free-play'),
        DeclareLaunchArgument('damper', default_value='false', description='start shimmy_damper'),
        DeclareLaunchArgument('damper_gain', default_value='50.0', description='[N m s/rad]'),
        DeclareLaunchArgument('record', default_value='false', description='start the recorder'),
    ]
    config = LaunchConfiguration('config_file')
    nodes = [
        Node(package=PACKAGE, executable='gear_dynamics', name='gear_dynamics', output='screen',
             parameters=[params, {'clock_mode': clock, 'torsion': LaunchConfiguration('torsion'),
                                  'config_file': config, 'controller_in_loop': in_loop}]),
        Node(package=PACKAGE, executable='runway', name='runway', output='screen',
             parameters=[params, {'clock_mode': clock, 'config_file': config, 'use_sim_time': sim_time}]),
        Node(package=PACKAGE, executable='speed_ramp', name='speed_ramp', output='screen',
             parameters=[params, {'use_sim_time': sim_time}]),
        Node(package=PACKAGE, executable='shimmy_damper', name='shimmy_damper', output='screen',
             condition=IfCondition(damper),
             parameters=[params, {'gain': LaunchConfiguration('damper_gain'), 'use_sim_time': sim_time}]),
        Node(package=PACKAGE, executable='recorder', name='recorder', output='screen',
             condition=IfCondition(LaunchConfiguration('record')),
             parameters=[params, {'use_sim_time': sim_time}]),
    ]
    return LaunchDescription(arguments + nodes)
