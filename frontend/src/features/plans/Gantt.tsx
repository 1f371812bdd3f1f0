// The per-vehicle Gantt: an ECharts custom series drawing one rectangle per cycle, move or wait.
import type { EChartsCoreOption } from "echarts/core";
import type { CustomSeriesRenderItemAPI, CustomSeriesRenderItemParams, CustomSeriesRenderItemReturn } from "echarts";
import { useMemo } from "react";
import { EChart } from "../../components/EChart";
import { type GanttKind, layoutGantt, type GanttVehicleIn } from "../../lib/gantt";

const KIND_COLOURS: Record<GanttKind, string> = { cycle: "#0072b2", move: "#e69f00", wait: "#bbbbbb", other: "#cc79a7" };
const KINDS: GanttKind[] = ["cycle", "move", "wait", "other"];
const ROW_PX = 34;

function renderBar(params: CustomSeriesRenderItemParams, api: CustomSeriesRenderItemAPI): CustomSeriesRenderItemReturn {
  const row = api.value(0) as number;
  const start = api.coord([api.value(1), row]);
  const end = api.coord([api.value(2), row]);
  const height = (api.size?.([0, 1]) as number[])[1] * 0.6;
  const kind = KINDS[api.value(3) as number];
  const coordSys = params.coordSys as unknown as { x: number; y: number; width: number; height: number };
  const x = Math.max(start[0], coordSys.x);
  const width = Math.max(Math.min(end[0], coordSys.x + coordSys.width) - x, 0.5);
  return { type: "rect", shape: { x, y: start[1] - height / 2, width, height }, style: { fill: KIND_COLOURS[kind] } };
}

export function Gantt({ vehicles, shift_h }: { vehicles: GanttVehicleIn[]; shift_h: number }) {
  const layout = useMemo(() => layoutGantt(vehicles), [vehicles]);
  const option = useMemo(
    (): EChartsCoreOption => ({
      animation: false,
      tooltip: {
        formatter: (item: { value: [number, number, number, number, string] }) => {
          const [row, start, end, kind, label] = item.value;
          return `${layout.rows[row]}: ${KINDS[kind]} ${label}<br/>${start.toFixed(2)}–${end.toFixed(2)} h`;
        },
      },
      grid: { left: 150, right: 20, top: 10, bottom: 40 },
      xAxis: { type: "value", min: 0, max: Math.max(shift_h, layout.end_h), name: "hours into the shift", nameLocation: "middle", nameGap: 26 },
      yAxis: { type: "category", data: layout.rows, inverse: true },
      dataZoom: [{ type: "inside", xAxisIndex: 0 }],
      series: [
        {
          type: "custom",
          renderItem: renderBar,
          encode: { x: [1, 2], y: 0 },
          data: layout.bars.map((bar) => [bar.row, bar.start_h, bar.end_h, KINDS.indexOf(bar.kind), bar.label]),
        },
      ],
    }),
    [layout, shift_h],
  );
  return (
    <div data-testid="gantt" data-bars={layout.bars.length}>
      <EChart option={option} height_px={layout.rows.length * ROW_PX + 60} label="Each vehicle's cycles, moves and waiting through the shift" />
      <ul className="legend-items inline" aria-label="Gantt legend">
        {KINDS.slice(0, 3).map((kind) => (
          <li key={kind}>
            <span className="swatch" style={{ background: KIND_COLOURS[kind] }} aria-hidden="true" /> {kind}
          </li>
        ))}
      </ul>
    </div>
  );
}
