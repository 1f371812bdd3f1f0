import type { ReactNode } from "react";

export interface TableRow {
  key: string;
  cells: ReactNode[];
}

/** A plain table: a header row of column names, then one row per item. */
export function DataTable({ columns, rows, caption, testId }: { columns: string[]; rows: TableRow[]; caption?: string; testId?: string }) {
  return (
    <table data-testid={testId}>
      {caption ? <caption className="visually-hidden">{caption}</caption> : null}
      <thead>
        <tr>
          {columns.map((column) => (
            <th scope="col" key={column}>
              {column}
            </th>
          ))}
        </tr>
      </thead>
      <tbody>
        {rows.map((row) => (
          <tr key={row.key}>
            {row.cells.map((cell, i) => (
              <td key={columns[i] ?? i}>{cell}</td>
            ))}
          </tr>
        ))}
      </tbody>
    </table>
  );
}
