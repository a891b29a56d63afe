# broken on purpose (a bus profile): not a python-can interface
interface: no_such_can_interface
channel: can9
