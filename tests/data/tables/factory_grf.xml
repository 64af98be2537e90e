<?xml version="1.0" encoding="UTF-8" ?>
<!-- A ground reaction force on the compass walker's swing foot, for tests/test_factory.py -->
<OpenSimDocument Version="30000">
	<ExternalLoads name="factory_grf">
		<objects>
			<ExternalForce name="Swing_GRF">
				<applied_to_body>swing_foot</applied_to_body>
				<force_expressed_in_body>ground</force_expressed_in_body>
				<force_identifier>swing_force_v</force_identifier>
			</ExternalForce>
		</objects>
		<datafile>factory_grf.sto</datafile>
	</ExternalLoads>
</OpenSimDocument>
