"""pyserial URL handlers of the mock robot: ``protocol_mock`` serves ``mock://`` URLs.

pyserial imports ``<package>.protocol_<scheme>`` for every package named in
``serial.protocol_handler_packages``; ``import mock_robot`` adds this package there.
"""
